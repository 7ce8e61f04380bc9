//! Maps: loading ROS map_server files, the built-in maps, procedural map families, rendering.

pub mod cli;
