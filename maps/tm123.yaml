# tm123: written by `trainer maps`, ROS map_server format
image: tm123.pgm
resolution: 0.038461538461538464
origin: [-10.0, -10.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
