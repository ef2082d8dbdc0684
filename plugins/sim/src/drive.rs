//! What drives a closing's joints: tendons at equal effort, springs and
//! servos (a tendon-form hand), or a coupled hand's drive — its mimic
//! joints following their drivers (a joint equality in MuJoCo) and each
//! driver a position servo of the file's drive stiffness (the Inspire RH56's
//! linear actuators seen at their driver joints).
//!
//! Equal effort for a coupled hand: every driver that moves a contact is
//! commanded past its grasp angle so that its servo pushes with the same
//! torque `drive_torque_nm` at the grasp posture (a position-controlled
//! hand's squeeze); a driver that moves no contact is held at its angle.

use crate::effort::{Effort, Tendons};
use crate::options::SimOptions;
use handopt_core::{Actuation, Error, GraspSystem};
use handopt_model::TomlHand;
use nalgebra::DMatrix;

/// The joint actuation of a closing.
pub(crate) struct Drive {
    /// The tendons and their effort: R f_t per joint at a posture (none
    /// on a coupled hand without tendons).
    pub tendons: Tendons,
    /// Spring stiffness per joint (N·m/rad).
    pub ks: Vec<f64>,
    /// Spring pre-load θ0 per joint (rad).
    pub preload: Vec<f64>,
    /// Servo stiffness of directly driven joints (held at `target`).
    pub servo: Vec<Option<f64>>,
    /// The servos' targets (rad).
    pub target: Vec<f64>,
    /// The grasp posture (rad).
    pub posture: Vec<f64>,
    /// The direction each joint closes in (the start posture is opened
    /// against it); 0 on joints held where they are.
    pub closes: Vec<f64>,
    pub limits: Vec<(f64, f64)>,
    /// A hand with mimic joints: how they follow their drivers.
    pub coupling: Option<Coupling>,
    /// The drive torque of a coupled hand without tendons (N·m).
    pub drive_torque_nm: Option<f64>,
}

/// How a hand's mimic joints follow their drivers.
pub(crate) struct Coupling {
    /// Each joint's (driver, multiplier); None on drivers.
    pub of: Vec<Option<(usize, f64)>>,
    /// The coupling matrix S (joint × driver) the torque balance is read
    /// through (the equalities' torques lie in its left null space).
    pub s: DMatrix<f64>,
}

impl Drive {
    /// The actuation torque of joint k at posture q: R f_t(q) − K(q + θ0),
    /// or the servo's k(q* − q).
    pub fn torque(&self, k: usize, q: &[f64]) -> f64 {
        match self.servo[k] {
            Some(kk) => kk * (self.target[k] - q[k]),
            None => self.tendons.torques(q)[k] - self.ks[k] * (q[k] + self.preload[k]),
        }
    }

    /// Whether joint k is off its limits at q (a joint at a limit carries
    /// a torque the balance does not see).
    pub fn free(&self, k: usize, q: f64) -> bool {
        q > self.limits[k].0 + 1e-3 && q < self.limits[k].1 - 1e-3
    }

    /// The stiffness holding joint k near q (spring, or servo).
    pub fn stiffness(&self, k: usize) -> f64 {
        self.servo[k].unwrap_or(self.ks[k])
    }

    /// The grasp posture opened by `open` against each joint's closing
    /// direction, within the limits.
    pub fn opened(&self, open: f64) -> Vec<f64> {
        (0..self.posture.len())
            .map(|k| {
                (self.posture[k] - open * self.closes[k]).clamp(self.limits[k].0, self.limits[k].1)
            })
            .collect()
    }
}

/// Each joint's limits (a continuous joint: ±π).
fn limits(hand: &TomlHand) -> Vec<(f64, f64)> {
    let pi = std::f64::consts::PI;
    hand.body
        .joints
        .iter()
        .map(|j| j.limits.unwrap_or((-pi, pi)))
        .collect()
}

/// The coupling of a hand with mimic joints: per joint (driver,
/// multiplier) and the matrix S; None without mimic joints.
fn coupling(hand: &TomlHand, design: &handopt_core::Design) -> Result<Option<Coupling>, Error> {
    let c = hand.couplings(design)?;
    if c.iter().all(Option::is_none) {
        return Ok(None);
    }
    let drivers: Vec<usize> = (0..c.len()).filter(|&k| c[k].is_none()).collect();
    let mut s = DMatrix::zeros(c.len(), drivers.len());
    for (k, ck) in c.iter().enumerate() {
        let (d, m) = ck.unwrap_or((k, 1.0));
        if let Some(col) = drivers.iter().position(|&x| x == d) {
            s[(k, col)] = m;
        }
    }
    Ok(Some(Coupling { of: c, s }))
}

/// The drive of a grasp of a tendon-form hand (mimic joints, if any,
/// coupled to their drivers).
fn tendon_drive(
    hand: &TomlHand,
    gs: &GraspSystem,
    design: &handopt_core::Design,
    opts: &SimOptions,
) -> Result<Drive, Error> {
    let Actuation::Tendon { r, kt, ks } = &gs.actuation else {
        unreachable!("tendon form")
    };
    let js = joint_state(hand, gs)?;
    let (nq, nt) = (js.posture.len(), js.n_tendons);
    let tendons = Tendons {
        r: r.columns(0, nt).into_owned(),
        kt: kt[..nt].to_vec(),
        // Equal effort: every tendon at the same force, or every actuator
        // pulled by the same stroke (docs/physics.md, "Effort").
        effort: match opts.stroke_m {
            Some(m) => Effort::Stroke(m),
            None => Effort::Force(opts.tendon_force_n),
        },
        // Set to the start posture once it is found.
        open: js.posture.clone(),
    };
    // Direct drives (servos) hold their joints at the grasp's angle.
    let servo: Vec<Option<f64>> = (0..nq)
        .map(|k| (nt..r.ncols()).find(|&a| r[(k, a)] != 0.0).map(|a| kt[a]))
        .collect();
    let closes = (0..nq)
        .map(|k| {
            if servo[k].is_some() {
                0.0
            } else {
                tendons.closing_sign(k)
            }
        })
        .collect();
    Ok(Drive {
        tendons,
        ks: ks.clone(),
        preload: js.preload.clone(),
        servo,
        target: js.posture.clone(),
        posture: js.posture.clone(),
        closes,
        limits: limits(hand),
        coupling: coupling(hand, design)?,
        drive_torque_nm: None,
    })
}

fn joint_state<'a>(
    hand: &TomlHand,
    gs: &'a GraspSystem,
) -> Result<&'a handopt_core::JointState, Error> {
    gs.joints
        .as_ref()
        .ok_or_else(|| Error::input(&hand.file, "grasps", "joint-level state"))
}

/// The side each column of S moves the grasp's contacts: the sign of
/// Σ_i n_iᵀ J_i s (n_i into the object); 0 where it moves none.
fn closing_sides(gs: &GraspSystem, s: &DMatrix<f64>) -> Vec<f64> {
    let moved = &gs.j * s;
    (0..s.ncols())
        .map(|z| {
            let push: f64 = gs
                .contacts
                .iter()
                .enumerate()
                .map(|(i, c)| c.normal.dot(&moved.fixed_view::<3, 1>(3 * i, z)))
                .sum();
            if push.abs() < 1e-9 {
                0.0
            } else {
                push.signum()
            }
        })
        .collect()
}

/// The drive of a grasp of a hand coupled by mimic joints alone (no
/// tendons: the URDF default, rigid synergies of its drive stiffness).
fn coupled_drive(
    hand: &TomlHand,
    gs: &GraspSystem,
    design: &handopt_core::Design,
    opts: &SimOptions,
) -> Result<Drive, Error> {
    let Actuation::Synergy { kz, .. } = &gs.actuation else {
        unreachable!("synergy form")
    };
    if hand.spec.synergies.is_some() {
        return Err(Error::input(
            &hand.file,
            "synergies",
            "a tendon-form hand ([[tendons]]) or one coupled by mimic joints: a synergy matrix S couples joints in no way an engine can simulate",
        ));
    }
    let Some(coupling) = coupling(hand, design)? else {
        return Err(Error::input(
            &hand.file,
            "tendons",
            "a tendon-form hand ([[tendons]]) or one coupled by mimic joints: this hand has neither (each joint its own synergy, nothing to pull or drive)",
        ));
    };
    if opts.stroke_m.is_some() {
        return Err(Error::setting(
            "stroke_m",
            format!(
                "a tendon-form hand: {} is driven by position servos at its driver joints, its effort the drive torque (drive_torque_nm)",
                hand.file
            ),
        ));
    }
    let js = joint_state(hand, gs)?;
    let nq = js.posture.len();
    let (c, s) = (&coupling.of, &coupling.s);
    let drivers: Vec<usize> = (0..nq).filter(|&k| c[k].is_none()).collect();
    let sides = closing_sides(gs, s);
    let torque = opts.drive_torque_nm;
    let (mut servo, mut target, mut closes) = (vec![None; nq], js.posture.clone(), vec![0.0; nq]);
    for (z, &d) in drivers.iter().enumerate() {
        let kd = kz[(z, z)];
        servo[d] = Some(kd);
        target[d] += sides[z] * torque / kd;
        for k in 0..nq {
            closes[k] += sides[z] * s[(k, z)];
        }
    }
    Ok(Drive {
        tendons: Tendons {
            r: DMatrix::zeros(nq, 0),
            kt: Vec::new(),
            effort: Effort::Force(0.0),
            open: js.posture.clone(),
        },
        ks: vec![0.0; nq],
        preload: vec![0.0; nq],
        servo,
        target,
        posture: js.posture.clone(),
        closes,
        limits: limits(hand),
        coupling: Some(coupling),
        drive_torque_nm: Some(torque),
    })
}

/// The drive of a grasp: tendon form, or coupled by mimic joints.
pub(crate) fn of(
    hand: &TomlHand,
    gs: &GraspSystem,
    design: &handopt_core::Design,
    opts: &SimOptions,
) -> Result<Drive, Error> {
    match gs.actuation {
        Actuation::Tendon { .. } => tendon_drive(hand, gs, design, opts),
        Actuation::Synergy { .. } => coupled_drive(hand, gs, design, opts),
    }
}
