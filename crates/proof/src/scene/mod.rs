//! The scene: what is rendered, as the geometry processor receives it.

pub mod builtin;
pub mod error;
pub mod file;
pub mod hint;
pub mod load;
pub mod mesh;
pub mod model;

pub use error::SceneError;
pub use file::{default_scene, load_scene, parse_scene};
pub use mesh::{Mesh, MeshPart};
pub use model::*;
