# Fixed risk attitude: behavioral entropy with Prelec alpha = 3.0 (thesis hb_3.0).
scorers: [behavioral:3.0]
