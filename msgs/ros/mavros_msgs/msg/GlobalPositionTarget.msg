# A WGS-84 setpoint for MAVLink SET_POSITION_TARGET_GLOBAL_INT, as MAVROS takes it on
# setpoint_raw/global.
# Wire-compatible definition of the standard mavros_msgs/GlobalPositionTarget, for the rclpy
# test peer only.

std_msgs/Header header

# How altitude is measured (MAVLink MAV_FRAME values).
uint8 coordinate_frame
uint8 FRAME_GLOBAL_INT = 5
uint8 FRAME_GLOBAL_REL_ALT = 6
uint8 FRAME_GLOBAL_TERRAIN_ALT = 11

# Bits of the fields the autopilot ignores.
uint16 type_mask
uint16 IGNORE_LATITUDE = 1
uint16 IGNORE_LONGITUDE = 2
uint16 IGNORE_ALTITUDE = 4
uint16 IGNORE_VX = 8
uint16 IGNORE_VY = 16
uint16 IGNORE_VZ = 32
uint16 IGNORE_AFX = 64
uint16 IGNORE_AFY = 128
uint16 IGNORE_AFZ = 256
uint16 FORCE = 512
uint16 IGNORE_YAW = 1024
uint16 IGNORE_YAW_RATE = 2048

# Position: degrees, and metres (above mean sea level, home or terrain, by coordinate_frame).
float64 latitude
float64 longitude
float32 altitude

# Velocity (m/s) and acceleration (m/s^2) or force (FORCE set), ENU.
geometry_msgs/Vector3 velocity
geometry_msgs/Vector3 acceleration_or_force

# Yaw (rad) and yaw rate (rad/s).
float32 yaw
float32 yaw_rate
