//! The rust-hdl blocks of the capture gateware, one job each; [`top::Top`] only wires them.

pub mod arbiter;
pub mod channel;
pub mod fifo;
pub mod framer;
pub mod gather;
pub mod history;
pub mod top;
pub mod uart;
