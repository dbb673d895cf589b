//! The rust-hdl blocks of the capture gateware, one job each; [`top::Top`] only wires them.
//!
//! In the order a pulse meets them: [`reset_sync`], [`ticker`], [`channel`] (with
//! [`history`]), [`gather`], [`grant`], [`arbiter`], [`fifo`], [`drops`], [`status`],
//! [`framer`], [`uart`], and beside the data path [`leds`]; in front of the sensor pins of a
//! `--self-test` build, [`self_test`].

pub mod arbiter;
pub mod channel;
pub mod drops;
pub mod fifo;
pub mod framer;
pub mod gather;
pub mod grant;
pub mod history;
pub mod leds;
pub mod reset_sync;
pub mod self_test;
pub mod status;
pub mod ticker;
pub mod top;
pub mod uart;
