image: mrpt_uwb_hall.pgm
resolution: 0.040000
origin: [-3.080000, -9.280000, 0.000000]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
