use crate::{harness, one};
use cairn_bt::Status::*;

#[test]
fn delay_waits_then_runs_its_child() {
    let mut h = harness(&one("Delay:\n  seconds: 1.0\n  child: AlwaysSuccess"));
    assert_eq!(h.tick(), Running);
    h.advance(0.5);
    assert_eq!(h.tick(), Running);
    assert_eq!(h.ticks("Delay[0]/AlwaysSuccess[0]"), 0);
    h.advance(0.5);
    assert_eq!(h.tick(), Success);
    assert_eq!(h.ticks("Delay[0]/AlwaysSuccess[0]"), 1);
}
