//! Every integration test of this crate in one binary, each file a
//! module: a test binary compiles anew the generic code it uses (the
//! stack over its rotor count), and one per file took most of the build.

mod campaign;
mod closed_loop;
mod failures;
mod fuzz_corpus;
mod landing_poses;
mod mavlink_client;
mod mission_poses;
mod mission_stage;
mod offboard;
mod orbit_poses;
mod paper_table3;
mod poses;
mod scenario_files;
mod sticks;
mod sweep;
mod wind;
