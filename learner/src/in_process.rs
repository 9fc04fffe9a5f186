//! The in-process transport of the on-policy loop: the acting side (a
//! [`vms_proto::acting::Acting`], `vms_actor::acting`'s teacher or student) lives in the same
//! process; a broadcast applies the version to it, and asking for a chunk collects one. `vms
//! train`, `vms distill` and the benches run the loop with it; the learner service runs the
//! same loop over zenoh.

use std::time::Duration;

use vms_proto::acting::Acting;
use vms_proto::PolicyWeights;

use crate::error::LearnerError;
use crate::train_loop::{Incoming, Transport};

/// One acting side, followed in process: one chunk per published version.
pub struct InProcess<A> {
    pub acting: A,
    fresh: bool,
}

impl<A> InProcess<A> {
    pub fn new(acting: A) -> InProcess<A> {
        InProcess {
            acting,
            fresh: false,
        }
    }
}

fn acting_error(e: vms_proto::acting::ActingError) -> LearnerError {
    LearnerError::Batch(format!("acting: {e}"))
}

impl<A: Acting> Transport<A::Chunk> for InProcess<A> {
    fn publish(&mut self, w: &PolicyWeights) -> Result<(), LearnerError> {
        self.acting.apply(w).map_err(acting_error)?;
        self.fresh = true;
        Ok(())
    }

    fn next(&mut self, _timeout: Duration) -> Result<Option<Incoming<A::Chunk>>, LearnerError> {
        if !std::mem::take(&mut self.fresh) {
            return Ok(None);
        }
        let c = self.acting.collect().map_err(acting_error)?;
        Ok(Some(Incoming::Chunk(Box::new(c))))
    }
}
