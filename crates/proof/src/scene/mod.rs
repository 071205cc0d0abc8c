//! The scene: what is rendered, as the geometry processor receives it.

pub mod builtin;
pub mod error;
pub mod load;
pub mod mesh;

pub use error::SceneError;
pub use mesh::{Mesh, MeshPart};
