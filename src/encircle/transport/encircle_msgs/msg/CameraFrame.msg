# A camera frame for the drone's onboard planner (the encircling mission), from the world:
# the image (or, with camera.render: geometry, the detection computed from the scene), when
# it was taken, and the drone's AHRS reading of the attitude at the frame's stamp (the AHRS is
# a sensor: the world reads it, as it reads every sensor). The drone handles the frame in the
# tick given, before its coordination and its law.

std_msgs/Header header
uint32 tick              # the physics tick the frame reaches the planner in
uint32 seq               # frames sent so far to this drone, this one included (from 1)
float64 taken            # [s] the capture time by the world's clock
bool late                # true: look the pose up at the stamp (latency or a camera clock offset)
float64 stamp            # [s] the frame's time by the camera's clock
float64[3] attitude      # the AHRS reading at the stamp: roll, pitch, yaw [rad]
sensor_msgs/Image image  # camera.render: image (rgb8); empty otherwise
bool geometric           # camera.render: geometry: the detection below instead of an image
float64[] pixels         # the detected boundary pixels, (column, row) pairs, flattened
float64[] region_centroid  # the spill region's centroid [px] (empty: none detected)
uint32 region_area_px
uint32 regions
