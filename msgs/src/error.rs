/*!
The error type of the message validators.

Every variant carries the offending value, so a node shell can log one line that says what was
wrong with a message it dropped.
*/

/// Why a message (or a value meant for one) was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MsgError {
    /// A message type with no `.msg` definition in [`crate::definitions`].
    #[error("no definition of message type {0}")]
    UnknownType(String),
    /// A time or duration in seconds was NaN or infinite.
    #[error("time in seconds is not finite: {0}")]
    NonFiniteTime(f64),
    /// A time point before the epoch: rclcpp and rclpy refuse to hold one.
    #[error("time is negative: {0} s")]
    NegativeTime(f64),
    /// A time or duration that does not fit `int32` seconds.
    #[error("time {0} s does not fit builtin_interfaces (int32 seconds)")]
    TimeOutOfRange(f64),
    /// A nanosecond count that does not fit `int32` seconds.
    #[error("{0} ns does not fit builtin_interfaces (int32 seconds)")]
    NanosOutOfRange(i64),
    /// `nanosec` must stay below one second.
    #[error("nanosec is {0}, not below 1000000000")]
    NanosecNotNormalised(u32),
    /// A grid layout with the wrong number of dimensions.
    #[error("layout has {found} dimensions, expected {expected}")]
    DimensionCount {
        /// Dimensions expected.
        expected: usize,
        /// Dimensions found.
        found: usize,
    },
    /// A grid layout dimension with an unexpected label.
    #[error("layout dimension {index} is labelled {found:?}, expected {expected:?}")]
    DimensionLabel {
        /// Index of the dimension in `layout.dim`.
        index: usize,
        /// The label expected there.
        expected: &'static str,
        /// The label found.
        found: String,
    },
    /// A grid layout dimension whose stride does not match the sizes.
    #[error("layout dimension {index} has stride {found}, expected {expected}")]
    DimensionStride {
        /// Index of the dimension in `layout.dim`.
        index: usize,
        /// The stride implied by the sizes.
        expected: u64,
        /// The stride found.
        found: u32,
    },
    /// A grid layout with padding in front of the data.
    #[error("layout data_offset is {0}, expected 0")]
    DataOffset(u32),
    /// A grid whose cell count does not fit the `uint32` fields of the message.
    #[error("a {rows}x{cols} grid does not fit uint32 sizes")]
    GridTooLarge {
        /// Rows requested.
        rows: usize,
        /// Columns requested.
        cols: usize,
    },
    /// An array whose length does not match the shape declared beside it.
    #[error("{field} has {found} entries, expected {expected}")]
    Length {
        /// The array field.
        field: &'static str,
        /// Length implied by the shape.
        expected: u64,
        /// Length found.
        found: usize,
    },
    /// A scalar field that is NaN or infinite.
    #[error("{field} is not finite: {value}")]
    NonFinite {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// An array entry that is NaN or infinite.
    #[error("{field}[{index}] is not finite: {value}")]
    NonFiniteAt {
        /// The array field.
        field: &'static str,
        /// Index of the first bad entry.
        index: usize,
        /// Its value.
        value: f32,
    },
    /// A fraction outside `[0, 1]`.
    #[error("{field} is {value}, outside [0, 1]")]
    OutsideUnitRange {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A map resolution that is not a positive number of metres.
    #[error("resolution is {0} m/cell, expected a positive finite value")]
    Resolution(f32),
    /// An empty agent id.
    #[error("agent id is empty")]
    EmptyAgentId,
    /// An agent id that cannot be a ROS namespace token.
    #[error("agent id {0:?} is not a ROS name token (a letter, then letters, digits or '_')")]
    InvalidAgentId(String),
    /// A relative topic name that is empty or not relative.
    #[error("topic {0:?} is not a relative ROS topic name")]
    InvalidRelativeTopic(String),
    /// A grid coordinate below zero.
    #[error("{field} is negative: {value}")]
    NegativeCell {
        /// The field.
        field: &'static str,
        /// Its value.
        value: i32,
    },
    /// A cell outside the grid the receiver knows.
    #[error("cell ({row}, {col}) is outside the {rows}x{cols} grid")]
    CellOutsideGrid {
        /// Row of the cell.
        row: i32,
        /// Column of the cell.
        col: i32,
        /// Rows of the grid.
        rows: usize,
        /// Columns of the grid.
        cols: usize,
    },
    /// A snapshot side that has no centre cell.
    #[error("snapshot side is {0}, expected an odd positive number")]
    SnapshotSide(u32),
    /// A noise filter name that is not one of the known ones.
    #[error("unknown noise filter {0:?}, expected \"nonoise\", \"mean\" or \"fisheye\"")]
    UnknownNoiseFilter(String),
    /// A header in another frame than the one the message is defined in.
    #[error("frame_id is {found:?}, expected {expected:?}")]
    FrameId {
        /// The frame the message must use.
        expected: &'static str,
        /// The frame found.
        found: String,
    },
    /// A relative name asked of a topic that is global, not one per vehicle.
    #[error("topic {0:?} is global, it has no per-vehicle name")]
    NotVehicleTopic(&'static str),
    /// A WGS-84 position that is half given (one of latitude and longitude NaN, the other not)
    /// or outside |latitude| <= 90°, |longitude| <= 180°.
    #[error(
        "latitude {latitude}, longitude {longitude} is no WGS-84 position: expected both NaN \
         (where allowed) or |latitude| <= 90 and |longitude| <= 180"
    )]
    LatLon {
        /// Latitude found (degrees).
        latitude: f64,
        /// Longitude found (degrees).
        longitude: f64,
    },
    /// A map datum too close to a pole for a tangent-plane map.
    #[error("map datum latitude is {0}, expected |latitude| <= 80")]
    DatumLatitude(f64),
    /// A grid cell size that is not a positive number of metres.
    #[error("cell_size_m is {0}, expected a positive finite length")]
    CellSize(f64),
    /// A grid without cells.
    #[error("a {rows}x{cols} grid has no cells")]
    EmptyGrid {
        /// Rows declared.
        rows: u32,
        /// Columns declared.
        cols: u32,
    },
    /// The same agent id twice in a list that has one entry per agent.
    #[error("agent id {0:?} is listed twice")]
    DuplicateAgentId(String),
}
