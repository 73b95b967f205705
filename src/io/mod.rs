//! MOTChallenge I/O.
