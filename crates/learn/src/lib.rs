//! The estimator's learning pipeline, from frames to a scored model.
//!
//! # Brief overview
//!
//! * [`dataset`] — NPY frames and ground truths of headless episodes, as the thesis stores
//!   them (`hetpatrol dataset`), written by [`npy`].
//! * `train` — the VAE-UNet trained on frames generated on the fly (or read from NPY), with
//!   validation on held-out seeds, checkpoints and a resume that keeps the optimiser's
//!   moments (`adam`) (`hetpatrol train`; feature `vae`).
//! * `evaluate` — the thesis's four tests under a named protocol: the thesis's own (the
//!   network alone, one pass, uint8 frames) or the estimator node's (`hetpatrol evaluate`;
//!   feature `vae`).
//!
//! * `planner` — the learned ASV planner (dueling double DQN, prioritised replay) trained on
//!   the headless fleet (`hetpatrol train-planner`; feature `vae`).
//!
//! Episodes come from `hetpatrol_fleet::HeadlessBus`: the same node cores that run live, so a
//! model is trained on exactly what the estimator node will be fed.
#![warn(missing_docs)]

#[cfg(feature = "vae")]
pub mod adam;
pub mod dataset;
#[cfg(feature = "vae")]
pub mod evaluate;
pub mod npy;
#[cfg(feature = "vae")]
pub mod planner;
#[cfg(feature = "vae")]
pub mod train;
