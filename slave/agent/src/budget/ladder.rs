//! The cloud's quality levels, finest first: the configured voxel and precision at level 0,
//! then each level about a fifth cheaper (voxel 10 % coarser, step 15 % coarser), and at
//! the bottom a narrower region of interest. Also the cost model that predicts one
//! level's bytes from another's: points go as the region's width over the voxel's area
//! (the cloud is a surface seen from above), bits per point as a constant plus three
//! times the log of the voxel over the step (the sequential coder's deltas along rows).

use thiserror::Error;

/// One setting of the cloud: what the budget controller chooses between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QualityLevel {
    /// Voxel edge of the downsampling, metres.
    pub voxel_m: f64,
    /// Largest quantisation step of the codec, metres.
    pub precision_m: f64,
    /// The region of interest's width (across the bed) as a share of the configured one.
    pub region_width_scale: f64,
}

/// Why a ladder cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LadderError {
    /// The finest setting is not a positive, finite voxel and step.
    #[error(
        "the finest setting needs a positive voxel and step, got {voxel_m} m and {precision_m} m"
    )]
    InvalidTop {
        /// The voxel given, metres.
        voxel_m: f64,
        /// The step given, metres.
        precision_m: f64,
    },
}

/// Each level's voxel is this much coarser than the one above.
const VOXEL_RATIO: f64 = 1.1;
/// Each level's step is this much coarser than the one above.
const PRECISION_RATIO: f64 = 1.15;
/// The coarsest voxel the ladder goes to before it narrows the region, metres: beyond it
/// the fit no longer sees the torso's shape.
pub const MAX_VOXEL_M: f64 = 0.040;
/// The coarsest step, metres.
pub const MAX_PRECISION_M: f64 = 0.010;
/// The region's width at the ladder's last levels (the torso stays, the bed's edges and
/// the arms go).
const REGION_WIDTH_SCALES: [f64; 2] = [0.85, 0.7];
/// Bits per point the coder spends whatever the step (the model's constant).
const BITS_PER_POINT_BASE: f64 = 8.0;

/// The quality levels, finest (index 0) to coarsest.
#[derive(Debug, Clone, PartialEq)]
pub struct QualityLadder {
    levels: Vec<QualityLevel>,
}

impl QualityLadder {
    /// The ladder down from `voxel_m` and `precision_m` (the configured, finest setting).
    pub fn from_top(voxel_m: f64, precision_m: f64) -> Result<QualityLadder, LadderError> {
        if !(voxel_m.is_finite() && voxel_m > 0.0 && precision_m.is_finite() && precision_m > 0.0) {
            return Err(LadderError::InvalidTop {
                voxel_m,
                precision_m,
            });
        }
        let mut levels = vec![QualityLevel {
            voxel_m,
            precision_m,
            region_width_scale: 1.0,
        }];
        let (mut voxel, mut precision) = (voxel_m, precision_m);
        while voxel * VOXEL_RATIO <= MAX_VOXEL_M.max(voxel_m) {
            voxel *= VOXEL_RATIO;
            precision = (precision * PRECISION_RATIO).min(MAX_PRECISION_M.max(precision_m));
            levels.push(QualityLevel {
                voxel_m: voxel,
                precision_m: precision,
                region_width_scale: 1.0,
            });
        }
        for scale in REGION_WIDTH_SCALES {
            levels.push(QualityLevel {
                voxel_m: voxel,
                precision_m: precision,
                region_width_scale: scale,
            });
        }
        Ok(QualityLadder { levels })
    }

    /// How many levels.
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// Never: a ladder has at least its top.
    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    /// Level `index`, clamped to the coarsest.
    pub fn level(&self, index: usize) -> QualityLevel {
        self.levels[index.min(self.levels.len() - 1)]
    }

    /// The levels, finest first.
    pub fn levels(&self) -> &[QualityLevel] {
        &self.levels
    }

    /// The model's relative cost of a frame at level `index` (bytes up to a factor that
    /// depends on the scene, which the controller measures).
    pub fn relative_cost(&self, index: usize) -> f64 {
        let level = self.level(index);
        let points = level.region_width_scale / (level.voxel_m * level.voxel_m);
        let bits = BITS_PER_POINT_BASE + 3.0 * (level.voxel_m / level.precision_m).max(1.0).log2();
        points * bits
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, reason = "tests")]
mod tests {
    use super::*;

    #[test]
    fn starts_at_the_configured_setting_and_gets_cheaper_all_the_way_down() {
        let ladder = QualityLadder::from_top(0.010, 0.001).unwrap();
        assert_eq!(ladder.level(0).voxel_m, 0.010);
        assert_eq!(ladder.level(0).precision_m, 0.001);
        assert!(ladder.len() > 10, "{}", ladder.len());
        for i in 1..ladder.len() {
            let ratio = ladder.relative_cost(i) / ladder.relative_cost(i - 1);
            // Each step saves something but never more than a third: no cliff.
            assert!((0.65..1.0).contains(&ratio), "level {i}: {ratio}");
            assert!(ladder.level(i).voxel_m >= ladder.level(i - 1).voxel_m);
        }
        let bottom = ladder.level(usize::MAX);
        assert!(bottom.voxel_m <= MAX_VOXEL_M && bottom.region_width_scale < 1.0);
    }

    #[test]
    fn a_coarse_top_still_has_the_region_levels() {
        let ladder = QualityLadder::from_top(0.05, 0.02).unwrap();
        assert_eq!(ladder.len(), 3);
        assert!(QualityLadder::from_top(0.0, 0.001).is_err());
        assert!(QualityLadder::from_top(0.01, f64::NAN).is_err());
    }
}
