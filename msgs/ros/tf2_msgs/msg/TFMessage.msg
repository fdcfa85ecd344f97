# A batch of transforms, as published on /tf and /tf_static.
# Wire-compatible definition of the standard tf2_msgs/TFMessage, for the rclpy test peer only.

geometry_msgs/TransformStamped[] transforms
