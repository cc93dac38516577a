//! What the vehicle can do: filled in below.
