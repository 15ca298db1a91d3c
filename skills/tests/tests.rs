//! cairn-skills' integration tests, a module per topic.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

mod icp;
mod identify;
mod in_hand;
mod localize;
mod pick_place;
mod seats;
