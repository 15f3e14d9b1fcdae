//! The offline stage for any serial chain (`robot::Chain`): joint-space bake specs
//! ([`JointSpec`]), one entry posed as the joint-space Hermite-Simpson NLP
//! (`collocation::joint::JointCollocation`) and solved ([`solve_joint_entry`]), the batch
//! ([`JointBake`]) on the task-space batch's worker pool, cancel, progress and checkpoint,
//! written as a `library::JointLibrary`, and the check against the spec.

pub mod batch;
pub mod check;
pub mod ik;
pub mod solve;
pub mod spec;

pub use batch::{JointBake, JointPlan, merge_joint_files, solve_all_joint};
pub use check::{check_joint_entries, check_joint_structure};
pub use solve::solve_joint_entry;
pub use spec::{JointSpec, JointSpecEntry, PoseTarget, joint_problem_hash};
