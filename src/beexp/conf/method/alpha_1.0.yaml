# Fixed risk attitude: behavioral entropy with Prelec alpha = 1.0 (thesis hb_1.0).
scorers: [behavioral:1.0]
