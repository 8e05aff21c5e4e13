//! walkertrack sim (being written).
