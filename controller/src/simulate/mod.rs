//! Closed-loop simulation (being written).
