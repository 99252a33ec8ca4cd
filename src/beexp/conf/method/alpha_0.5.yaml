# Fixed risk attitude: behavioral entropy with Prelec alpha = 0.5 (thesis hb_0.5).
scorers: [behavioral:0.5]
