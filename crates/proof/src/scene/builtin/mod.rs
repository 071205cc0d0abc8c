//! Built-in meshes (placeholder: being written).
