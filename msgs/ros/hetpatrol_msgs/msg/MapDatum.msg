# Where the grid lies on Earth, so that a bridge can convert between WGS-84, the map frame and
# grid cells without the params file.
# Published latched (transient local) on /map/datum by the world.
#
# Conventions:
# - map is ENU (x east, y north, z up; metres): the plane tangent to the WGS-84 ellipsoid at
#   the origin (latitude, longitude), which is the grid's south-west corner (the outer corner
#   of cell (rows-1, 0)).
# - With rotation = 0, cell (row, col) has its centre at
#     x = (col + 0.5) * cell_size_m,  y = (rows - row - 0.5) * cell_size_m
#   in map: row 0 is the north row, columns run east, rows run south.
# - Otherwise the grid is turned by rotation (counter-clockwise) about the origin: that point
#   (x, y) lies at (x cos(rotation) - y sin(rotation), x sin(rotation) + y cos(rotation)).

# stamp: when the map was loaded; frame_id: "map".
std_msgs/Header header

# WGS-84 latitude and longitude of the map origin (degrees).
float64 latitude
float64 longitude

# Height of the lake surface (m); 0 when unknown.
float64 altitude

# Side of a square cell (m).
float64 cell_size_m

# Yaw of the grid's column axis from east (rad, counter-clockwise); 0 = columns run east, rows
# run south.
float64 rotation

# Grid shape.
uint32 rows
uint32 cols

# False for a map that is not on Earth (a text map placed at 0 deg, 0 deg).
bool georeferenced
