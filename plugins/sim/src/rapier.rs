//! rapier as an [`Engine`]: the world of `world.rs` stepped in process,
//! the tendon torques applied to the two bodies of each joint every step.

use crate::contacts::{self, ContactReading};
use crate::engine::{Advanced, Ended, Engine, LoadRamp, ObjectState, Watch};
use crate::world::{self, World, n3, v};
use handopt_core::Error;
use nalgebra::Vector3;
use rapier3d_f64::prelude::*;

impl Engine for World {
    fn advance(
        &mut self,
        steps: usize,
        ramp: Option<&LoadRamp>,
        watch: &Watch,
    ) -> Result<Advanced, Error> {
        let mut out = Advanced {
            steps: 0,
            ended: Ended::Ran,
            load: 0.0,
            v_before: self.object().v,
        };
        for i in 1..=steps {
            if let Some(r) = ramp {
                out.load = r.at(r.k0 + i);
                let b = &mut self.world.bodies[self.object];
                b.reset_forces(true);
                b.reset_torques(true);
                b.add_force(v(&(r.force * out.load)), true);
                b.add_torque(v(&(r.torque * out.load)), true);
            }
            out.v_before = self.object().v;
            step(self);
            out.steps = i;
            if let Some(e) = watch.ended(&self.object()) {
                out.ended = e;
                return Ok(out);
            }
            if ramp.is_some_and(|r| out.load >= r.until) {
                break;
            }
        }
        Ok(out)
    }

    fn object(&self) -> ObjectState {
        let b = &self.world.bodies[self.object];
        let r = b.rotation();
        ObjectState {
            x: n3(b.translation()),
            r: [r.w, r.x, r.y, r.z],
            v: n3(b.linvel()),
            w: n3(b.angvel()),
        }
    }

    fn mass(&self) -> f64 {
        self.world.bodies[self.object].mass()
    }

    fn angles(&self) -> Vec<f64> {
        angles(self)
    }

    fn gravity(&self) -> Vector3<f64> {
        n3(self.world.gravity)
    }

    fn set_gravity(&mut self, dir: Option<Vector3<f64>>) -> Result<(), Error> {
        world::set_gravity(self, dir);
        Ok(())
    }

    fn release(&mut self) -> Result<(), Error> {
        world::release(self);
        Ok(())
    }

    fn read(&self, mu: f64) -> Result<ContactReading, Error> {
        Ok(contacts::read(
            self,
            self.world.integration_parameters.dt,
            mu,
        ))
    }

    fn fork(&self) -> Result<Self, Error> {
        Ok(fork(self))
    }

    /// No CCD: a trial stops once the object has moved 2 mm, and nothing
    /// moves fast (it is for the closing's links at the largest tendon
    /// force). Measured: the same results to the bit on the pinch grasp,
    /// ~8 % less time.
    fn for_loading(&mut self) {
        for (_, b) in self.world.bodies.iter_mut() {
            b.enable_ccd(false);
        }
    }
}

/// One time step: the tendon torques on the two bodies of each joint, then
/// the engine.
fn step(w: &mut World) {
    // Under a stroke the tensions follow the posture: this step's torques
    // from this step's angles.
    if let Some(t) = &w.tendons {
        let tau = t.torques(&angles(w));
        for (j, x) in w.joints.iter_mut().zip(tau) {
            j.torque = x;
        }
    }
    for j in &w.joints {
        w.world.bodies[j.child].reset_torques(true);
        w.world.bodies[j.parent].reset_torques(true);
    }
    for j in &w.joints {
        let axis_w = *w.world.bodies[j.child].rotation() * j.axis;
        w.world.bodies[j.child].add_torque(axis_w * j.torque, true);
        w.world.bodies[j.parent].add_torque(-axis_w * j.torque, true);
    }
    w.world.step_with_events(&crate::contacts::HardFinger, &());
}

/// Joint angles from the bodies' rotations (the engine's revolute angle).
fn angles(w: &World) -> Vec<f64> {
    w.joints
        .iter()
        .map(|j| {
            let r1 = *w.world.bodies[j.parent].rotation() * j.frame1;
            let r2 = *w.world.bodies[j.child].rotation() * j.frame2;
            let e = r1.inverse() * r2;
            let a = e.x.clamp(-1.0, 1.0).asin() * 2.0;
            if r1.dot(r2) < 0.0 { -a } else { a }
        })
        .collect()
}

/// A copy of a world to step on its own (the pipelines are workspaces and
/// start empty; bodies, colliders, joints, contacts and their warm starts
/// are copied).
fn fork(w: &World) -> World {
    let p = &w.world;
    World {
        world: PhysicsWorld {
            gravity: p.gravity,
            integration_parameters: p.integration_parameters,
            physics_pipeline: PhysicsPipeline::new(),
            collision_pipeline: CollisionPipeline::new(),
            islands: p.islands.clone(),
            broad_phase: p.broad_phase.clone(),
            narrow_phase: p.narrow_phase.clone(),
            bodies: p.bodies.clone(),
            colliders: p.colliders.clone(),
            impulse_joints: p.impulse_joints.clone(),
            multibody_joints: p.multibody_joints.clone(),
            soft_bodies: p.soft_bodies.clone(),
            ccd_solver: p.ccd_solver.clone(),
        },
        joints: w.joints.clone(),
        links: w.links.clone(),
        object: w.object,
        object_collider: w.object_collider,
        tendons: w.tendons.clone(),
    }
}
