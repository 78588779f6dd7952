//! Evaluation against ground truth: PSNR/SSIM tables (`eval`) and the registration task of the
//! paper's Sec. IV (`register`). Imports `net` (the runner it scores) and `image`.

pub mod eval;
pub mod register;
