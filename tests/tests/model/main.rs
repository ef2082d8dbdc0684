//! The model and its metrics: SynGrasp reference matrices, actuation forms,
//! invariance properties, margins, parameter ranges, robustness, the grasp
//! wrench space, pre-loads and URDF hands; and the code's own shape (house.rs). One test binary (each binary links
//! the whole program, physics engine included; twenty of them took most of a
//! fresh `cargo test`).

mod actuation_forms;
mod house;
mod invariance;
mod margin;
mod preload;
mod ranges;
mod reference_matrices;
mod robustness;
mod urdf;
mod urdf_hands;
mod wrench_space;
