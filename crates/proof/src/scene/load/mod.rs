//! Mesh file loaders (placeholder: being written).
