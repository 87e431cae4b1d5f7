//! Polynomial VMC (Ch. 3).
