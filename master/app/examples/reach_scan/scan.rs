//! One placement scanned over the bodies and targets.

use super::*;

/// Everything measured at one placement.
pub(crate) struct Row {
    pub(crate) index: usize,
    pub(crate) home: Option<(&'static str, [f64; JOINTS])>,
    /// Per body, per target.
    pub(crate) outcomes: Vec<Vec<Outcome>>,
    pub(crate) hidden: [f64; 3],
    pub(crate) bed_hits: usize,
}

impl Row {
    pub(crate) fn count(&self, pred: impl Fn(&Outcome) -> bool) -> usize {
        self.outcomes.iter().flatten().filter(|o| pred(o)).count()
    }

    pub(crate) fn reached(&self) -> usize {
        self.count(|o| matches!(o, Outcome::Path { .. }))
    }

    pub(crate) fn per_target(&self, target: usize) -> usize {
        self.outcomes
            .iter()
            .filter(|b| matches!(b[target], Outcome::Path { .. }))
            .count()
    }

    /// Least margin of joint `j` over the reached goals, degrees.
    pub(crate) fn least_margin_deg(&self, j: usize) -> f64 {
        self.outcomes
            .iter()
            .flatten()
            .filter_map(|o| match o {
                Outcome::Path { q, .. } => Some(margins_deg(q)[j]),
                _ => None,
            })
            .fold(f64::NAN, f64::min)
    }
}

pub(crate) fn scan(
    index: usize,
    placement: &Placement,
    arm: &Arm,
    bodies: &[Vec<Option<Target<'_>>>],
    skin_in_bed: &[Point3<f64>],
) -> Row {
    let robot_base_from_bed = placement.bed_from_robot_base.inverse();
    let arm = &Arm {
        flange_from_probe_tip: probe_tool_for(&placement.bed_from_robot_base),
        ..*arm
    };
    let home = solve_home(arm, &robot_base_from_bed);
    let Some((_, home_q)) = home else {
        return Row {
            index,
            home,
            outcomes: Vec::new(),
            hidden: [f64::NAN; 3],
            bed_hits: 0,
        };
    };
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15 ^ index as u64);
    let soft = arm.soft_limits_rad();
    let mut seeds = vec![home_q];
    seeds.extend((1..SEEDS).map(|_| std::array::from_fn(|j| 0.9 * soft[j] * rng.symmetric())));
    let outcomes: Vec<Vec<Outcome>> = bodies
        .iter()
        .map(|targets| {
            targets
                .iter()
                .map(|t| match t {
                    Some(t) => evaluate(arm, &home_q, t, &robot_base_from_bed, &seeds),
                    None => Outcome::NoTruth,
                })
                .collect()
        })
        .collect();
    // A landing with a link in the bed is no landing.
    let outcomes: Vec<Vec<Outcome>> = outcomes
        .into_iter()
        .map(|body| {
            body.into_iter()
                .map(|o| match o {
                    Outcome::Path { q, .. } if hits_bed(&q, &placement.bed_from_robot_base) => {
                        Outcome::Bed
                    }
                    other => other,
                })
                .collect()
        })
        .collect();
    let bed_hits = outcomes
        .iter()
        .flatten()
        .filter(|o| **o == Outcome::Bed)
        .count();
    Row {
        index,
        home,
        outcomes,
        hidden: hidden_shares(&home_q, &placement.bed_from_robot_base, skin_in_bed),
        bed_hits,
    }
}
