//! rapier plant.
