"""The ROS 2 bridge: a robot's camera, clouds and odometry in, goals out, over rmw_zenoh's keys and CDR."""
