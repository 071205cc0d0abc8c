//! One module per subcommand, plus what they share.

pub mod bench;
pub mod common;
pub mod compare;
pub mod figures;
pub mod pick;
pub mod render;
pub mod simulate;
pub mod stress;
pub mod turntable;
pub mod view;
