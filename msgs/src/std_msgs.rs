/*!
`std_msgs`: the header and the float array that carries exact grids.

Grids (ground truth, importance estimate and its standard deviation, idleness maps) travel as
[`Float32MultiArray`] because any ROS tool decodes it and it keeps float32 values exactly. The
layout is always two dimensions labelled `rows` then `cols`, row-major, `data_offset = 0`; use
[`Float32MultiArray::grid`] to build one and [`Float32MultiArray::grid_shape`] to check one that
arrived. The georeference (cell size, origin) is not in this message: it is on `/map` and
`/map/datum`. The topics are in [`crate::topics`].
*/

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::{check_all_finite, ros_type, MsgError};

/// The frame every grid, pose and sample of the suite is expressed in (REP-105 `map`: ENU,
/// metres, fixed to the lake).
pub const FRAME_MAP: &str = "map";

/// Label of the first (slow) dimension of a grid layout.
pub const GRID_ROWS_LABEL: &str = "rows";
/// Label of the second (fast) dimension of a grid layout.
pub const GRID_COLS_LABEL: &str = "cols";

/// Stamp and coordinate frame of a message.
///
/// Mirrors `std_msgs/msg/Header.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct Header {
    /// Time the data refers to (sim time under `use_sim_time`).
    pub stamp: Time,
    /// Frame the data is expressed in.
    pub frame_id: String,
}

impl Header {
    /// A header in the [`FRAME_MAP`] frame.
    pub fn map(stamp: Time) -> Self {
        Header {
            stamp,
            frame_id: FRAME_MAP.to_owned(),
        }
    }

    /// Checks the stamp and that the frame is `expected`.
    ///
    /// # Errors
    /// [`MsgError::FrameId`], or the stamp's [`Time::validate`] error.
    pub fn validate_in(&self, expected: &'static str) -> Result<(), MsgError> {
        if self.frame_id != expected {
            return Err(MsgError::FrameId {
                expected,
                found: self.frame_id.clone(),
            });
        }
        self.stamp.validate()
    }
}

/// One dimension of a multi-array layout.
///
/// Mirrors `std_msgs/msg/MultiArrayDimension.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct MultiArrayDimension {
    /// Name of the dimension.
    pub label: String,
    /// Number of entries along it.
    pub size: u32,
    /// This size times every later size (so `dim[0].stride` is the whole element count).
    pub stride: u32,
}

/// Shape of a multi-array.
///
/// Mirrors `std_msgs/msg/MultiArrayLayout.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Hash, Default)]
pub struct MultiArrayLayout {
    /// Dimensions, slowest first.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding entries before the first element.
    pub data_offset: u32,
}

/// A float32 array with a layout.
///
/// Mirrors `std_msgs/msg/Float32MultiArray.msg`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Float32MultiArray {
    /// Shape of `data`.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f32>,
}

/// A colour, each channel in `[0, 1]`.
///
/// Mirrors `std_msgs/msg/ColorRGBA.msg`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct ColorRGBA {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity.
    pub a: f32,
}

ros_type!("std_msgs": Header, MultiArrayDimension, MultiArrayLayout, Float32MultiArray, ColorRGBA);

impl Float32MultiArray {
    /// A row-major `rows`×`cols` grid with the labelled layout every hetpatrol grid uses.
    ///
    /// # Errors
    /// [`MsgError::Length`] when `data` does not hold `rows * cols` values,
    /// [`MsgError::GridTooLarge`] when that count does not fit `uint32`.
    pub fn grid(rows: usize, cols: usize, data: Vec<f32>) -> Result<Self, MsgError> {
        let too_large = MsgError::GridTooLarge { rows, cols };
        let rows32 = u32::try_from(rows).map_err(|_| too_large.clone())?;
        let cols32 = u32::try_from(cols).map_err(|_| too_large.clone())?;
        let cells = rows32.checked_mul(cols32).ok_or(too_large)?;
        if data.len() as u64 != u64::from(cells) {
            return Err(MsgError::Length {
                field: "data",
                expected: u64::from(cells),
                found: data.len(),
            });
        }
        Ok(Float32MultiArray {
            layout: MultiArrayLayout {
                dim: vec![
                    MultiArrayDimension {
                        label: GRID_ROWS_LABEL.to_owned(),
                        size: rows32,
                        stride: cells,
                    },
                    MultiArrayDimension {
                        label: GRID_COLS_LABEL.to_owned(),
                        size: cols32,
                        stride: cols32,
                    },
                ],
                data_offset: 0,
            },
            data,
        })
    }

    /// The `(rows, cols)` of a grid built like [`Float32MultiArray::grid`].
    ///
    /// Anything else is rejected rather than guessed at: a column-major or padded array would
    /// otherwise be read transposed or shifted without any sign of it.
    ///
    /// # Errors
    /// [`MsgError::DimensionCount`], [`MsgError::DimensionLabel`], [`MsgError::DimensionStride`],
    /// [`MsgError::DataOffset`] or [`MsgError::Length`].
    pub fn grid_shape(&self) -> Result<(usize, usize), MsgError> {
        let dims = &self.layout.dim;
        if dims.len() != 2 {
            return Err(MsgError::DimensionCount {
                expected: 2,
                found: dims.len(),
            });
        }
        for (index, expected) in [GRID_ROWS_LABEL, GRID_COLS_LABEL].into_iter().enumerate() {
            if dims[index].label != expected {
                return Err(MsgError::DimensionLabel {
                    index,
                    expected,
                    found: dims[index].label.clone(),
                });
            }
        }
        let (rows, cols) = (dims[0].size, dims[1].size);
        let cells = u64::from(rows) * u64::from(cols);
        for (index, expected) in [cells, u64::from(cols)].into_iter().enumerate() {
            if u64::from(dims[index].stride) != expected {
                return Err(MsgError::DimensionStride {
                    index,
                    expected,
                    found: dims[index].stride,
                });
            }
        }
        if self.layout.data_offset != 0 {
            return Err(MsgError::DataOffset(self.layout.data_offset));
        }
        if self.data.len() as u64 != cells {
            return Err(MsgError::Length {
                field: "data",
                expected: cells,
                found: self.data.len(),
            });
        }
        // u32 always fits usize on the targets we build for (32 and 64 bit).
        Ok((rows as usize, cols as usize))
    }

    /// Rejects NaN and infinite entries, which no grid of the suite may hold.
    ///
    /// # Errors
    /// [`MsgError::NonFiniteAt`] naming the first bad index.
    pub fn check_finite(&self) -> Result<(), MsgError> {
        check_all_finite("data", &self.data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_2x3() -> Float32MultiArray {
        Float32MultiArray::grid(2, 3, vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5]).unwrap()
    }

    #[test]
    fn grid_builds_labelled_row_major_layout() {
        let g = grid_2x3();
        let dims = &g.layout.dim;
        assert_eq!(dims.len(), 2);
        assert_eq!(
            (dims[0].label.as_str(), dims[0].size, dims[0].stride),
            ("rows", 2, 6)
        );
        assert_eq!(
            (dims[1].label.as_str(), dims[1].size, dims[1].stride),
            ("cols", 3, 3)
        );
        assert_eq!(g.layout.data_offset, 0);
        assert_eq!(g.grid_shape(), Ok((2, 3)));
    }

    #[test]
    fn grid_rejects_wrong_length_and_overflow() {
        assert_eq!(
            Float32MultiArray::grid(2, 3, vec![0.0; 5]),
            Err(MsgError::Length {
                field: "data",
                expected: 6,
                found: 5
            })
        );
        assert_eq!(
            Float32MultiArray::grid(1 << 16, 1 << 16, Vec::new()),
            Err(MsgError::GridTooLarge {
                rows: 1 << 16,
                cols: 1 << 16
            })
        );
    }

    #[test]
    fn empty_grid_is_a_valid_shape() {
        let g = Float32MultiArray::grid(0, 4, Vec::new()).unwrap();
        assert_eq!(g.grid_shape(), Ok((0, 4)));
    }

    #[test]
    fn grid_shape_rejects_wrong_dimension_count() {
        let mut g = grid_2x3();
        g.layout.dim.pop();
        assert_eq!(
            g.grid_shape(),
            Err(MsgError::DimensionCount {
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            Float32MultiArray::default().grid_shape(),
            Err(MsgError::DimensionCount {
                expected: 2,
                found: 0
            })
        );
    }

    #[test]
    fn grid_shape_rejects_swapped_or_foreign_labels() {
        let mut g = grid_2x3();
        g.layout.dim[0].label = "column_index".into();
        assert_eq!(
            g.grid_shape(),
            Err(MsgError::DimensionLabel {
                index: 0,
                expected: "rows",
                found: "column_index".into()
            })
        );
        let mut g = grid_2x3();
        g.layout.dim[1].label = "rows".into();
        assert!(matches!(
            g.grid_shape(),
            Err(MsgError::DimensionLabel { index: 1, .. })
        ));
    }

    #[test]
    fn grid_shape_rejects_wrong_strides() {
        let mut g = grid_2x3();
        g.layout.dim[0].stride = 3;
        assert_eq!(
            g.grid_shape(),
            Err(MsgError::DimensionStride {
                index: 0,
                expected: 6,
                found: 3
            })
        );
        let mut g = grid_2x3();
        g.layout.dim[1].stride = 1;
        assert_eq!(
            g.grid_shape(),
            Err(MsgError::DimensionStride {
                index: 1,
                expected: 3,
                found: 1
            })
        );
    }

    #[test]
    fn grid_shape_rejects_offset_and_length_mismatch() {
        let mut g = grid_2x3();
        g.layout.data_offset = 1;
        assert_eq!(g.grid_shape(), Err(MsgError::DataOffset(1)));
        let mut g = grid_2x3();
        g.data.push(1.0);
        assert_eq!(
            g.grid_shape(),
            Err(MsgError::Length {
                field: "data",
                expected: 6,
                found: 7
            })
        );
    }

    #[test]
    fn grid_shape_survives_sizes_whose_product_overflows_u32() {
        let mut g = grid_2x3();
        g.layout.dim[0].size = u32::MAX;
        g.layout.dim[1].size = u32::MAX;
        assert!(matches!(
            g.grid_shape(),
            Err(MsgError::DimensionStride { index: 0, .. })
        ));
    }

    #[test]
    fn check_finite_rejects_nan() {
        let mut g = grid_2x3();
        assert!(g.check_finite().is_ok());
        g.data[4] = f32::NEG_INFINITY;
        assert!(matches!(
            g.check_finite(),
            Err(MsgError::NonFiniteAt {
                field: "data",
                index: 4,
                ..
            })
        ));
    }

    #[test]
    fn header_validate_in_checks_frame_and_stamp() {
        let h = Header::map(Time::ZERO);
        assert_eq!(h.validate_in(FRAME_MAP), Ok(()));
        let other = Header {
            frame_id: "odom".into(),
            ..h.clone()
        };
        assert_eq!(
            other.validate_in(FRAME_MAP),
            Err(MsgError::FrameId {
                expected: "map",
                found: "odom".into()
            })
        );
        let bad_stamp = Header {
            stamp: Time {
                sec: 0,
                nanosec: 2_000_000_000,
            },
            ..h
        };
        assert!(bad_stamp.validate_in(FRAME_MAP).is_err());
    }
}
