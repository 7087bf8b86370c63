//! The robot as a multibody system (Pinocchio's split): the immutable [`model::Model`], the
//! caller-owned [`data::Data`] the algorithms write, the joint motion model and the spatial
//! (screw-theory) algebra they are written in.

pub mod data;
pub mod joint;
pub mod model;
pub mod spatial;
