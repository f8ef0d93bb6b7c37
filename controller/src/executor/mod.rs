//! Multi-core executor of generated task graphs (being written).
