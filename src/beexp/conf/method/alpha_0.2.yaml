# Fixed risk attitude: behavioral entropy with Prelec alpha = 0.2 (thesis hb_0.2).
scorers: [behavioral:0.2]
