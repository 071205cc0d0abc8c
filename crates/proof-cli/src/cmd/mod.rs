//! One module per subcommand, plus what they share.

pub mod common;
pub mod render;
