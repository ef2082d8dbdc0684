//! # handopt-model
//!
//! The compliant soft-synergy grasp model of docs/design.md §3 as a built-in
//! plugin: DH kinematics ([`kinematics`]), object geometry ([`object`]), hand
//! files with synergy or tendon actuation ([`hand`]) and linearised-grasp
//! imports ([`linear`]). Each produces [`handopt_core::GraspSystem`]s.
//!
//! | file | role |
//! |---|---|
//! | `spec.rs` | the file schemas (`HandSpec`, `LinearGraspSpec`, `ContactsSpec`) and their validation |
//! | `kinematics.rs` | DH transforms, chain frames, point Jacobians |
//! | `object.rs` | sphere / cylinder / box / auto object: closest points, normals, ρ |
//! | `hand.rs` | `TomlHand`: hand file → `GraspSystem` per grasp and design |
//! | `linear.rs` | `LinearGrasp`: `handopt-linear-grasp/1` → `SingleGrasp` (one `GraspSystem`, no design) |
//! | `contacts.rs` | `ContactSet`: `handopt-contacts/1` → `SingleGrasp` with no joints |
//! | `mjcf.rs` | MJCF hands: a MuJoCo model's tree (defaults, classes, includes), springs, fixed tendons |

#![forbid(unsafe_code)]

pub mod body;
pub mod contacts;
pub mod hand;
pub mod kinematics;
pub mod linear;
pub mod mjcf;
pub mod object;
pub mod spec;
pub mod tree;
pub mod urdf;

pub use contacts::ContactSet;
pub use hand::{Scene, TomlHand};
pub use linear::{LinearGrasp, SingleGrasp};

use handopt_core::input::InputFile;
use handopt_core::{Error, HandModel, Registry};
use spec::{CONTACTS_SCHEMA, HAND_SCHEMA, LINEAR_SCHEMA};

fn load_hand(f: &InputFile) -> Result<Box<dyn HandModel>, Error> {
    Ok(Box::new(TomlHand::from_input(f)?))
}

fn load_linear(f: &InputFile) -> Result<Box<dyn HandModel>, Error> {
    Ok(Box::new(LinearGrasp::from_input(f)?))
}

fn load_contacts(f: &InputFile) -> Result<Box<dyn HandModel>, Error> {
    Ok(Box::new(ContactSet::from_input(f)?))
}

/// Register the hand loaders of this crate.
pub fn register(registry: &mut Registry) {
    registry.add_hand_loader(HAND_SCHEMA, load_hand);
    registry.add_hand_loader(LINEAR_SCHEMA, load_linear);
    registry.add_hand_loader(CONTACTS_SCHEMA, load_contacts);
}
