//! Every integration test of this crate in one binary, each file a
//! module: a test binary compiles anew the generic code it uses (the
//! stack over its rotor count), and one per file took most of the build.

mod commander;
mod refusals;
