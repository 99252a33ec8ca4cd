# Fixed risk attitude: behavioral entropy with Prelec alpha = 0.8 (thesis hb_0.8).
scorers: [behavioral:0.8]
