//! SIGINT and SIGTERM during `crowdsort track`: a handler (`signal-hook`) records the signal in
//! an atomic flag that the frame loops read between frames, so that a run stops at a frame
//! boundary, writes what it has and exits with the shell's code for the signal (130 for
//! SIGINT, 143 for SIGTERM). A second signal while the first is being handled ends the process
//! at once.

use std::fmt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use anyhow::{Context, Result};
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;

/// A signal that stops a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    /// Ctrl-C.
    Int,
    /// `kill` (the default signal), service managers.
    Term,
}

impl Signal {
    /// The process exit code for this signal (128 + its number, as shells report it).
    pub fn exit_code(self) -> u8 {
        match self {
            Signal::Int => 130,
            Signal::Term => 143,
        }
    }
}

impl fmt::Display for Signal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Signal::Int => "SIGINT",
            Signal::Term => "SIGTERM",
        })
    }
}

/// The stop request, set by the signal handlers.
#[derive(Clone)]
pub struct Stop {
    raised: Arc<AtomicBool>,
    which: Arc<AtomicUsize>,
}

impl Stop {
    /// Installs the handlers of SIGINT and SIGTERM (once a handler is installed, the signal no
    /// longer ends the process by itself: the loops must read [`Stop::signal`]).
    pub fn install() -> Result<Stop> {
        let stop = Stop {
            raised: Arc::new(AtomicBool::new(false)),
            which: Arc::new(AtomicUsize::new(0)),
        };
        for (sig, code) in [(SIGINT, Signal::Int), (SIGTERM, Signal::Term)] {
            // Registered first, so it sees the flag as the previous signal left it: the
            // second signal exits at once.
            flag::register_conditional_shutdown(
                sig,
                i32::from(code.exit_code()),
                stop.raised.clone(),
            )
            .and_then(|_| flag::register_usize(sig, stop.which.clone(), sig as usize))
            .and_then(|_| flag::register(sig, stop.raised.clone()))
            .with_context(|| format!("installing the {code} handler"))?;
        }
        Ok(stop)
    }

    /// The signal received, if any.
    pub fn signal(&self) -> Option<Signal> {
        if !self.raised.load(Ordering::SeqCst) {
            return None;
        }
        match self.which.load(Ordering::SeqCst) as i32 {
            SIGTERM => Some(Signal::Term),
            _ => Some(Signal::Int),
        }
    }
}

/// The error a stopped run returns: its message says where it stopped and how to go on;
/// `main` prints it and exits with [`Signal::exit_code`].
#[derive(Debug)]
pub struct Interrupted {
    /// The signal that stopped the run.
    pub signal: Signal,
    /// What was written and how to resume.
    pub message: String,
}

impl fmt::Display for Interrupted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Interrupted {}
