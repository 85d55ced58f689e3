//! Helpers shared by the protocol's integration tests.
#![allow(
    clippy::expect_used,
    clippy::unwrap_used,
    clippy::panic,
    reason = "tests fail by panicking"
)]
#![allow(dead_code, missing_docs)]

use arbitrary::{Arbitrary, Unstructured};
use rand::rngs::StdRng;
use rand::{RngCore, SeedableRng};
use teleecho_protocol::Message;

/// A deterministic source of random messages (mostly valid, some not).
pub struct Messages {
    rng: StdRng,
    buffer: Vec<u8>,
}

impl Messages {
    pub fn seeded(seed: u64) -> Messages {
        Messages {
            rng: StdRng::seed_from_u64(seed),
            buffer: vec![0; 8192],
        }
    }

    /// The next random message; `None` when the random bytes ran out mid-message.
    pub fn next_message(&mut self) -> Option<Message> {
        self.rng.fill_bytes(&mut self.buffer);
        Message::arbitrary(&mut Unstructured::new(&self.buffer)).ok()
    }

    pub fn rng(&mut self) -> &mut StdRng {
        &mut self.rng
    }
}
