//! Serial-chain rigid-body dynamics.
