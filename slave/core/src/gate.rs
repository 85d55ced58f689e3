//! The command gate: the first check every command passes, before it means anything.

use teleecho_protocol::{Command, NackReason, Role, SessionNonce};

/// Per-session admission of commands: the sender must hold the `console` role, the command
/// must carry this session's nonce and a sequence number above the last one admitted.
/// A refused command changes nothing here.
#[derive(Debug, Clone)]
pub struct CommandGate {
    role: Role,
    nonce: SessionNonce,
    last_admitted: u64,
}

impl CommandGate {
    /// A gate for a session whose peer certificate grants `role`.
    pub fn new(role: Role, nonce: SessionNonce) -> CommandGate {
        CommandGate {
            role,
            nonce,
            last_admitted: 0,
        }
    }

    /// Admits the command or says why not. Only an admitted command advances the sequence.
    pub fn admit(&mut self, command: &Command) -> Result<(), NackReason> {
        if self.role != Role::Console {
            return Err(NackReason::NotPermitted { role: self.role });
        }
        if command.nonce != self.nonce {
            return Err(NackReason::ForeignNonce);
        }
        if command.seq <= self.last_admitted {
            return Err(NackReason::StaleSequence {
                last_accepted: self.last_admitted,
            });
        }
        self.last_admitted = command.seq;
        Ok(())
    }

    /// The last sequence number admitted (0 before the first).
    pub fn last_admitted(&self) -> u64 {
        self.last_admitted
    }
}

#[cfg(test)]
mod tests {
    use teleecho_protocol::CommandBody;

    use super::*;

    fn command(nonce: u8, seq: u64) -> Command {
        Command {
            nonce: SessionNonce([nonce; 16]),
            seq,
            body: CommandBody::EStopClear,
        }
    }

    #[test]
    fn admits_increasing_sequences_of_this_session_only() {
        let mut gate = CommandGate::new(Role::Console, SessionNonce([1; 16]));
        assert_eq!(gate.admit(&command(1, 1)), Ok(()));
        assert_eq!(gate.admit(&command(1, 5)), Ok(()));
        assert_eq!(
            gate.admit(&command(1, 5)),
            Err(NackReason::StaleSequence { last_accepted: 5 })
        );
        assert_eq!(
            gate.admit(&command(1, 3)),
            Err(NackReason::StaleSequence { last_accepted: 5 })
        );
        assert_eq!(gate.admit(&command(2, 9)), Err(NackReason::ForeignNonce));
        // Refusals did not move the sequence.
        assert_eq!(gate.last_admitted(), 5);
        assert_eq!(gate.admit(&command(1, 6)), Ok(()));
    }

    #[test]
    fn observers_may_not_command() {
        let mut gate = CommandGate::new(Role::Observer, SessionNonce([1; 16]));
        assert_eq!(
            gate.admit(&command(1, 1)),
            Err(NackReason::NotPermitted {
                role: Role::Observer
            })
        );
        assert_eq!(gate.last_admitted(), 0);
    }
}
