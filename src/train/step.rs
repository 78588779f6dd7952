//! `Trainer`: one training step on the GPU kernels (forward, MSE, backward, optimizer) for a
//! batch of N x 1 x P x P patches, all activations resident, recorded into one submission. The
//! same stages can run one submission each, timed (`ten bench --train`).

use crate::engine::tensor::{GpuTensor, Layout};
use crate::engine::{Engine, Recorder};
use crate::error::{Error, Result};
use crate::kernels::adam::adam;
use crate::kernels::conv2d_backward_input::{conv2d_backward_input, scratch_len};
use crate::kernels::conv2d_backward_weight::{conv2d_backward_weight, partial_len};
use crate::kernels::mse::{self, mse};
use crate::kernels::op::{AdamStep, Conv2dShape, LossOp, SgdStep};
use crate::kernels::relu_backward::relu_backward;
use crate::kernels::sgd::sgd;
use crate::kernels::winograd::WinogradScratch;
use crate::net::conv::{algo, Algo, ConvChoice, WinogradSet};
use crate::net::model::{channels, param_count, slots, LAYERS, TEN};
use crate::net::network::{activations, forward_layer, pack, packed_buffers, winograd_scratch, Convs, SCRATCH_TILES};

/// The optimizer of a step.
#[derive(Clone, Copy, Debug)]
pub enum Opt {
    Sgd(SgdStep),
    Adam(AdamStep),
}

/// Loss convention: `Mean` = mean over the counted pixels of (Y-G)^2 (gradient 2(Y-G)/count);
/// `Caffe` = Caffe's EuclideanLoss, the paper's eq. (4) averaged over the batch:
/// 1/(2N) sum ||Y-G||^2 (gradient (Y-G)/N); `L1` = mean absolute error (gradient
/// sign(Y-G)/count). The reported loss is the per-pixel mean of the squared error (`Mean`,
/// `Caffe`) or of the absolute error (`L1`) over the counted pixels (see [`Trainer::with_margin`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Loss {
    Mean,
    Caffe,
    L1,
}

impl Loss {
    /// The loss kernel's op for `planes` h x w outputs with `margin`: absolute error for `L1`,
    /// and this convention's gradient scale over the counted pixels (the GPU step and its CPU
    /// reference both take it from here).
    pub fn op(self, planes: usize, h: usize, w: usize, margin: usize) -> LossOp {
        let mut op = LossOp { planes, h, w, margin, l1: self == Loss::L1, grad_scale: 0.0 };
        let count = op.count().max(1) as f32;
        op.grad_scale = match self {
            Loss::Mean => 2.0 / count,
            Loss::L1 => 1.0 / count,
            Loss::Caffe => 1.0 / planes as f32,
        };
        op
    }
}

pub struct Trainer {
    pub batch: usize,
    pub patch: usize,
    /// Pixels within `margin` of a patch's edge carry no loss (0: every pixel; the network's
    /// radius, 7: only pixels whose receptive field lies inside the patch); [`Trainer::with_margin`].
    margin: usize,
    pub params: wgpu::Buffer,
    grad: wgpu::Buffer,
    /// Momentum (SGD) or first moment (Adam).
    pub m: wgpu::Buffer,
    /// Second moment (Adam).
    pub v: wgpu::Buffer,
    packed: Vec<wgpu::Buffer>,
    scratch: wgpu::Buffer,
    /// How the convolutions run; the Winograd filters of the forward layers and of the input
    /// gradients that take Winograd, transformed on the device every step, and their scratch.
    /// Each layer's algorithm, decided once when the trainer is made: the forward convolution
    /// and the input gradient (`None` for C1, whose input needs none). Every step runs these.
    algos: [LayerAlgos; LAYERS],
    fwd_wino: WinogradSet,
    dx_wino: WinogradSet,
    wino_scratch: Option<WinogradScratch>,
    part: wgpu::Buffer,
    loss_part: wgpu::Buffer,
    /// x, then each layer's output (the forward pass's activations).
    acts: Vec<GpuTensor>,
    /// Gradients w.r.t. the output, then each hidden activation from the last to the first.
    grads: Vec<GpuTensor>,
    gt: GpuTensor,
}

/// The algorithms one layer of a training step runs, decided when the trainer is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerAlgos {
    pub layer: &'static str,
    pub forward: Algo,
    /// `None` for the first layer (its input needs no gradient).
    pub input_gradient: Option<Algo>,
}

/// One timed stage of `Trainer::profile`.
pub struct StageTime {
    pub name: String,
    pub seconds: f64,
    pub flops: f64,
}

impl Trainer {
    /// A trainer whose convolutions run as `--conv auto` picks them.
    pub fn new(engine: &Engine, params: &[f32], batch: usize, patch: usize) -> Result<Trainer> {
        Self::with_conv(engine, params, batch, patch, ConvChoice::Auto)
    }

    /// A trainer whose convolutions (forward and input gradients; the weight gradients stay
    /// direct) run as `conv` says, the algorithms fixed for its shapes now (tune first).
    pub fn with_conv(engine: &Engine, params: &[f32], batch: usize, patch: usize, conv: ConvChoice) -> Result<Trainer> {
        if params.len() != param_count() {
            return Err(Error::Shape(format!("trainer: {} parameters, TEN has {}", params.len(), param_count())));
        }
        let lay = |c| Layout::new(batch, c, patch, patch);
        let t = |c: usize| -> Result<GpuTensor> { Ok(GpuTensor { buffer: engine.storage("train grad", lay(c).bytes())?, layout: lay(c) }) };
        let acts = activations(engine, lay)?;
        let ch = channels();
        let grads = (1..=LAYERS).rev().map(|i| t(ch[i])).collect::<Result<Vec<_>>>()?;
        let gt = t(ch[LAYERS])?;
        let zeros = vec![0.0f32; param_count()];
        let ss = slots();
        let scratch_v = ss.iter().map(|s| scratch_len(*s)).max().unwrap_or(0);
        let part_v = ss.iter().map(|s| partial_len(batch, s.f)).max().unwrap_or(0);
        // The one decision per layer: the shapes the steps run (the input gradient's is the
        // transposed filter's), looked up once.
        let at = |f| algo(engine, conv, &Conv2dShape::new(batch, patch, patch, f));
        let algos: [LayerAlgos; LAYERS] = std::array::from_fn(|i| LayerAlgos {
            layer: TEN[i].name,
            forward: at(TEN[i].f),
            input_gradient: (i > 0).then(|| at(TEN[i].f.transposed())),
        });
        let tile = |a: Algo| match a {
            Algo::Winograd(m) => Some(m),
            Algo::Direct => None,
        };
        let fwd_wino = WinogradSet::on_device(engine, false, |i, _| tile(algos[i].forward))?;
        let dx_wino = WinogradSet::on_device(engine, true, |i, _| algos[i].input_gradient.and_then(tile))?;
        let wino_scratch = if !(fwd_wino.is_empty() && dx_wino.is_empty()) { Some(winograd_scratch(engine, SCRATCH_TILES)?) } else { None };
        Ok(Trainer {
            algos,
            fwd_wino,
            dx_wino,
            wino_scratch,
            batch,
            patch,
            margin: 0,
            params: engine.upload("params", params)?,
            grad: engine.upload("grad", &zeros)?,
            m: engine.upload("opt m", &zeros)?,
            v: engine.upload("opt v", &zeros)?,
            packed: packed_buffers(engine)?,
            scratch: engine.storage("scratch", (scratch_v * 16) as u64)?,
            part: engine.storage("wgrad partials", (part_v * 16) as u64)?,
            loss_part: engine.storage("loss partials", (mse::partial_len(engine, lay(1).count()) * 4) as u64)?,
            acts,
            grads,
            gt,
        })
    }

    /// The same trainer with a loss margin of `margin` pixels (see its field).
    /// Each layer's algorithms, as every step runs them.
    pub fn algorithms(&self) -> [LayerAlgos; LAYERS] {
        self.algos
    }

    /// [`Trainer::algorithms`] as `log.jsonl` records them: `{"c2": {"forward": "winograd F(4,5)",
    /// "input_gradient": "direct"}, ...}`.
    pub fn algorithms_json(&self) -> serde_json::Value {
        let m: serde_json::Map<String, serde_json::Value> = self
            .algos
            .iter()
            .zip(TEN)
            .map(|(a, l)| {
                let mut v = serde_json::json!({"forward": a.forward.name(l.f.k)});
                if let Some(g) = a.input_gradient {
                    v["input_gradient"] = g.name(l.f.k).into();
                }
                (a.layer.to_string(), v)
            })
            .collect();
        m.into()
    }

    pub fn with_margin(self, margin: usize) -> Trainer {
        Trainer { margin, ..self }
    }

    pub fn set_opt_state(&self, engine: &Engine, m: &[f32], v: &[f32]) -> Result<()> {
        engine.write(&self.m, 0, m)?;
        engine.write(&self.v, 0, v)
    }

    fn upload_batch(&self, engine: &Engine, input: &[f32], gt: &[f32]) -> Result<()> {
        let l = self.acts[0].layout;
        if input.len() != l.count() || gt.len() != l.count() {
            return Err(Error::Shape(format!("batch of {} / {} values for {l:?}", input.len(), gt.len())));
        }
        engine.write(&self.acts[0].buffer, 0, &l.pad(input))?;
        engine.write(&self.gt.buffer, 0, &l.pad(gt))?;
        Ok(())
    }

    /// The loss op of this trainer's output for `loss`.
    fn loss_op(&self, loss: Loss) -> LossOp {
        loss.op(self.batch, self.patch, self.patch, self.margin)
    }

    /// Records stage `i` of the step; returns its name and FLOPs. Stages: 0 pack, then the
    /// forward layers, the loss, the backward layers from the last to the first, the optimizer.
    fn stage(&self, rec: &mut Recorder, i: usize, loss: Loss, opt: Opt) -> Result<(String, f64)> {
        let ss = slots();
        let (n, p) = (self.batch, self.patch);
        let (fwd, lossi, opti) = (1..=LAYERS, LAYERS + 1, 2 * LAYERS + 2);
        Ok(match i {
            0 => {
                pack(rec, &self.params, &self.packed)?;
                self.fwd_wino.record(rec, &self.params)?;
                self.dx_wino.record(rec, &self.params)?;
                ("pack weights".into(), 0.0)
            }
            _ if fwd.contains(&i) => {
                let l = TEN[i - 1];
                let convs = Convs {
                    packed: &self.packed,
                    params: &self.params,
                    winograd: self.wino_scratch.as_ref().map(|s| (&self.fwd_wino, s)),
                    choice: ConvChoice::Direct,
                    algos: Some(self.algos.map(|a| a.forward)),
                };
                forward_layer(rec, &convs, &self.acts, i - 1)?;
                let f = l.f;
                (format!("forward {} {}->{} {}x{}", l.name, f.cin, f.cout, f.k, f.k), Conv2dShape::new(n, p, p, f).flops())
            }
            _ if i == lossi => {
                mse(rec, &self.acts[LAYERS], &self.gt, self.loss_op(loss), &self.grads[0], &self.loss_part)?;
                ("mse".into(), 0.0)
            }
            _ if i > lossi && i < opti => {
                // Layer li from the last to the first: weight gradient from its input and output
                // gradient, then (except for C1, whose input needs none) the input gradient
                // through the ReLU.
                let li = opti - 1 - i;
                let l = TEN[li];
                let dy = &self.grads[LAYERS - 1 - li];
                conv2d_backward_weight(rec, &self.acts[li], dy, ss[li], &self.part, &self.grad)?;
                let mut f = Conv2dShape::new(n, p, p, l.f).flops();
                if li > 0 {
                    let dx = &self.grads[LAYERS - li];
                    match (self.algos[li].input_gradient, &self.wino_scratch) {
                        (Some(Algo::Winograd(m)), Some(scratch)) => {
                            self.dx_wino.convolve(rec, (li, m), (dy, dx), &self.params, None, false, scratch)?
                        }
                        _ => conv2d_backward_input(rec, dy, &self.params, ss[li], &self.scratch, dx)?,
                    }
                    relu_backward(rec, &self.acts[li], dx)?;
                    f *= 2.0;
                }
                (format!("backward {} (dW{})", l.name, if li > 0 { ", dX" } else { "" }), f)
            }
            _ if i == opti => {
                let c = param_count();
                match opt {
                    Opt::Sgd(step) => sgd(rec, c, step, &self.params, &self.grad, &self.m)?,
                    Opt::Adam(a) => adam(rec, c, a, &self.params, &self.grad, &self.m, &self.v)?,
                }
                ("optimizer".into(), 0.0)
            }
            _ => return Err(Error::Shape(format!("no training stage {i}"))),
        })
    }

    /// Stages of one step (see `stage`).
    pub const STAGES: usize = 2 * LAYERS + 3;

    /// One step on (input, gt) plain N x 1 x P x P; returns the batch's per-pixel MSE (before the
    /// update).
    pub fn step(&self, engine: &Engine, input: &[f32], gt: &[f32], loss: Loss, opt: Opt) -> Result<f64> {
        self.upload_batch(engine, input, gt)?;
        engine.run("training step", |rec| {
            for i in 0..Self::STAGES {
                self.stage(rec, i, loss, opt)?;
            }
            Ok(())
        })?;
        self.loss(engine)
    }

    /// The same step, one submission per stage, timed (median of `runs`).
    pub fn profile(&self, engine: &Engine, input: &[f32], gt: &[f32], loss: Loss, opt: Opt, runs: usize) -> Result<Vec<StageTime>> {
        self.upload_batch(engine, input, gt)?;
        let mut out = Vec::new();
        for i in 0..Self::STAGES {
            let mut meta = (String::new(), 0.0);
            let seconds = crate::util::timing::median_seconds(runs, || {
                meta = engine.run("profiled stage", |rec| self.stage(rec, i, loss, opt))?;
                Ok::<(), crate::error::Error>(())
            })?;
            out.push(StageTime { name: meta.0, seconds, flops: meta.1 });
        }
        Ok(out)
    }

    fn loss(&self, engine: &Engine) -> Result<f64> {
        let n = mse::partial_len(engine, self.acts[0].layout.count());
        let v = engine.read(&self.loss_part, 0, n)?;
        Ok(v.iter().map(|&x| x as f64).sum::<f64>() / self.loss_op(Loss::Mean).count().max(1) as f64)
    }

    pub fn read_params(&self, engine: &Engine) -> Result<Vec<f32>> {
        engine.read(&self.params, 0, param_count())
    }
    pub fn read_opt_state(&self, engine: &Engine) -> Result<(Vec<f32>, Vec<f32>)> {
        Ok((engine.read(&self.m, 0, param_count())?, engine.read(&self.v, 0, param_count())?))
    }
    /// The last step's gradient (tests).
    pub fn read_grad(&self, engine: &Engine) -> Result<Vec<f32>> {
        engine.read(&self.grad, 0, param_count())
    }
}
