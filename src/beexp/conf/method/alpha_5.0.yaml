# Fixed risk attitude: behavioral entropy with Prelec alpha = 5.0 (thesis hb_5.0).
scorers: [behavioral:5.0]
