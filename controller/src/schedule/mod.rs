//! Task-graph scheduling (being written).
