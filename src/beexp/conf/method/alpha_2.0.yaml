# Fixed risk attitude: behavioral entropy with Prelec alpha = 2.0 (thesis hb_2.0).
scorers: [behavioral:2.0]
