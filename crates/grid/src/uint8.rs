//! The thesis's uint8 encoding of maps in [0, 1]: `⌊255·x⌋`. Its NPY datasets hold frames and
//! ground truths this way, its networks were trained and scored on them, and `hetpatrol
//! dataset` writes them so. One owner, so the writer and the evaluation's `--quantize`
//! cannot drift apart.

/// `⌊255·x⌋`; NaN and out-of-range values are clamped, never wrapped.
pub fn encode(x: f32) -> u8 {
    // `as` saturates and maps NaN to 0.
    (255.0 * x).clamp(0.0, 255.0) as u8
}

/// `x` after a round trip through [`encode`]: what a reader of the NPY file sees.
pub fn round_trip(x: f32) -> f32 {
    f32::from(encode(x)) / 255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_floors_and_clamps() {
        assert_eq!(encode(1.0), 255);
        assert_eq!(encode(0.5), 127);
        assert_eq!(encode(0.0), 0);
        assert_eq!(encode(f32::NAN), 0);
        assert_eq!(encode(-1.0), 0);
        assert_eq!(encode(7.0), 255);
    }

    #[test]
    fn round_trip_floors_to_a_multiple_of_one_255th() {
        assert_eq!(round_trip(1.0), 1.0);
        assert_eq!(round_trip(0.0), 0.0);
        // 0.5·255 = 127.5 → 127.
        assert_eq!(round_trip(0.5), 127.0 / 255.0);
        // Just below 1/255 falls to 0: a floor, not a rounding.
        assert_eq!(round_trip(0.9 / 255.0), 0.0);
    }
}
