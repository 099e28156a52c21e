//! Files in and out, the house rules every reader and writer of the project follows: outputs
//! written atomically ([`atomic`]), inputs read with a size limit per kind and only from
//! regular files ([`limits`]); a scene's files checked before it is resolved
//! ([`scene_files`]).
//!
//! The file formats themselves live with what they carry: point clouds in
//! [`crate::perception::io`], demonstrations in [`crate::action::demonstration`], scenes in
//! [`crate::scene`], models in [`crate::decision::model`].

pub mod atomic;
pub mod limits;
pub mod scene_files;

pub use atomic::{TempPath, write_atomically, write_atomically_with};
pub use limits::{InputKind, ReadLimits, read_bounded, read_bounded_string};
