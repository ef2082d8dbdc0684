//! The effort a closing is driven with, as the tendons deliver it.
//!
//! Two definitions of "equal effort": every tendon at the same *force*
//! (`tendon_force_n`), or every actuator pulling its tendon by the same
//! *stroke* (`stroke_m`), position-controlled, through the tendon's series
//! stiffness k_a (the hand file's `stiffness_n_per_m`): the tension is
//! f_t = k_a · max(0, M − Σ_j r_j (q_j − q_j^open)), q^open the closing's
//! start posture. The article's Eq. 19 gives "the same amount of effort to
//! the actuator" as the actuator's angles φ (its Appendix A closes the hand
//! by displacing the actuator's reference): the stroke. At equal force the
//! tension is the same whatever the design; at equal stroke it follows the
//! design (its radii and springs decide how far the tendon runs before the
//! fingers stop).

use nalgebra::DMatrix;

/// How the tendons are driven.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Effort {
    /// Every tendon at this force (N).
    Force(f64),
    /// Every actuator pulls its tendon by this stroke (m).
    Stroke(f64),
}

/// The tendons of a hand: moment arms, series stiffnesses and the effort.
#[derive(Clone, Debug)]
pub(crate) struct Tendons {
    /// Moment arms, joint × tendon (m).
    pub r: DMatrix<f64>,
    /// Series stiffness of each tendon (N/m).
    pub kt: Vec<f64>,
    pub effort: Effort,
    /// The start posture the stroke is measured from (rad).
    pub open: Vec<f64>,
}

impl Tendons {
    /// Each tendon's tension at posture q (N).
    pub fn tensions(&self, q: &[f64]) -> Vec<f64> {
        (0..self.r.ncols())
            .map(|t| match self.effort {
                Effort::Force(f) => f,
                Effort::Stroke(m) => {
                    let run: f64 = (0..self.r.nrows())
                        .map(|j| self.r[(j, t)] * (q[j] - self.open[j]))
                        .sum();
                    self.kt[t] * (m - run).max(0.0)
                }
            })
            .collect()
    }

    /// The tendon torque R f_t at each joint, at posture q (N·m). Under
    /// equal force, (Σ_t r_jt) f: the same arithmetic at every step.
    pub fn torques(&self, q: &[f64]) -> Vec<f64> {
        match self.effort {
            Effort::Force(f) => (0..self.r.nrows())
                .map(|j| (0..self.r.ncols()).map(|t| self.r[(j, t)]).sum::<f64>() * f)
                .collect(),
            Effort::Stroke(_) => {
                let f = self.tensions(q);
                (0..self.r.nrows())
                    .map(|j| (0..f.len()).map(|t| self.r[(j, t)] * f[t]).sum())
                    .collect()
            }
        }
    }

    /// The side each joint closes toward (the sign of Σ_t r_jt; 0 where no
    /// tendon acts).
    pub fn closing_sign(&self, j: usize) -> f64 {
        let s: f64 = (0..self.r.ncols()).map(|t| self.r[(j, t)]).sum();
        if s == 0.0 { 0.0 } else { s.signum() }
    }

    /// Whether the torques change with the posture (a stroke).
    pub fn vary(&self) -> bool {
        matches!(self.effort, Effort::Stroke(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stroke's tension is k_a times the stroke not yet run out, never
    /// a push; equal force is the force, whatever the posture.
    #[test]
    fn tensions_follow_the_stroke_left() {
        // One tendon over two joints, radii 9 and 7 mm, k_a 4000 N/m.
        let t = Tendons {
            r: DMatrix::from_row_slice(2, 1, &[0.009, 0.007]),
            kt: vec![4000.0],
            effort: Effort::Stroke(0.005),
            open: vec![0.1, 0.2],
        };
        let q = [0.3, 0.4];
        let run = 0.009 * 0.2 + 0.007 * 0.2;
        let f = 4000.0 * (0.005 - run);
        assert!((t.tensions(&q)[0] - f).abs() < 1e-12);
        let tau = t.torques(&q);
        assert!((tau[0] - 0.009 * f).abs() < 1e-12 && (tau[1] - 0.007 * f).abs() < 1e-12);
        // Run past the stroke: slack, no push.
        assert_eq!(t.tensions(&[1.0, 1.0])[0], 0.0);
        let f10 = Tendons {
            effort: Effort::Force(10.0),
            ..t
        };
        assert_eq!(f10.tensions(&q), vec![10.0]);
        assert!((f10.torques(&[9.0, 9.0])[1] - 0.07).abs() < 1e-15);
        assert!(!f10.vary());
    }
}
