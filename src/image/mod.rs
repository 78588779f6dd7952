//! Image data and what is done to it without a network: the f32 `Plane`, image files in and out
//! (8/16-bit gray, RGB, RGBA), the degradations and the noise measurement, PSNR and SSIM, and the
//! pictures for people (comparisons, false colour). Imports `cpu` (the bicubic upscale of a
//! plane) and `util`; nothing of the network.

pub mod degrade;
pub mod factor;
pub mod imageio;
pub mod metrics;
pub mod plane;
pub mod render;
