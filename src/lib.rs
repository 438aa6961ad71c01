//! flem
