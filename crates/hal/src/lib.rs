//! walkertrack hal (being written).
