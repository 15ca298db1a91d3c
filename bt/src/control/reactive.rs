//! ReactiveSequence and ReactiveFallback are mirrors: every child is ticked from the first
//! on each tick until one returns `stop` (Failure for the sequence, Success for the
//! fallback), which halts the others and is the result; a running child halts the rest and
//! makes the node Running; a skipped child is reset so that it is evaluated again.

use crate::status::Status;
use crate::tree::{Fault, Tree};

pub(crate) fn run(t: &mut Tree, id: usize, stop: Status) -> Result<Status, Fault> {
    let go_on = if stop == Status::Failure { Status::Success } else { Status::Failure };
    let mut all_skipped = true;
    t.set_status(id, Status::Running);
    let range = t.child_range(id);
    for (i, pos) in range.clone().enumerate() {
        let c = t.children[pos] as usize;
        let cs = t.tick_node(c)?;
        all_skipped &= cs == Status::Skipped;
        match cs {
            Status::Running => {
                t.halt_other_children(id, i as u32);
                return Ok(Status::Running);
            }
            Status::Skipped => t.halt_node(c),
            Status::Idle => return Err(t.error(c, "a child returned Idle")),
            s if s == stop => {
                t.reset_children(id);
                return Ok(stop);
            }
            _ => {}
        }
    }
    t.reset_children(id);
    Ok(if all_skipped { Status::Skipped } else { go_on })
}
