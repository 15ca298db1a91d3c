use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn inverter_swaps_and_passes_running() {
    let mut h = harness(&one("Inverter:\n  - TestAction: {results: [running, success, failure]}"));
    assert_eq!(h.tick(), Running);
    assert_eq!(h.tick(), Failure);
    assert_eq!(h.tick(), Success);
}
