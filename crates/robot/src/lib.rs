//! walkertrack robot (being written).
