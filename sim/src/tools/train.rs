//! Training the paper's 27-27-1 sigmoid net in f32 by back-propagation, and the precision report.
//!
//! Loss per sample is the paper's `E = ½ (d − o)²`, minimised by per-sample stochastic gradient
//! descent with momentum over pixels sampled once from the labelled frames. Every random choice
//! (pixel sampling, initial weights, the shuffle of each epoch) comes from one seed, the sigmoid
//! is the pure-Rust `libm::expf` (not the platform's libm), and the arithmetic runs on one thread
//! in a fixed order without fused multiply-adds, so the same frames and options give the same
//! weights bit for bit on any x86-64 or AArch64 host.

use super::ToolError;
use super::images::Labelled;
use super::photometric::Photometric;
use crate::noise::Rng;
use goji_core::exposure::{Normalisation, normalisation};
use goji_core::net::{Subsample, classify, neighbourhood, segment};
use goji_core::otsu;
use goji_core::weights::{FloatWeights, HIDDEN, INPUTS, InputMode, Weights};
use goji_core::{FrameView, Geometry, Mask};

/// One training pixel: its 3×3 RGB neighbourhood and its hand label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sample {
    /// The 27 net inputs in [`neighbourhood`] order.
    pub inputs: [u8; INPUTS],
    /// The label: plant (1) or soil (0).
    pub plant: bool,
    /// Its frame's input map ([`goji_core::exposure::normalisation`]; the identity when the net
    /// is trained on raw bytes): the net sees `inputs · gain + offset`.
    pub norm: Normalisation,
}

/// Knobs of [`train`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainOptions {
    /// Passes over the sampled pixels.
    pub epochs: usize,
    /// Step size of each per-sample update.
    pub learning_rate: f32,
    /// Momentum of the updates (0 = plain SGD).
    pub momentum: f32,
    /// Pixels sampled from each frame.
    pub pixels_per_image: usize,
    /// Draw half the pixels of each frame from its plant and half from its soil.
    pub balanced: bool,
    /// Photometrically changed copies of each frame sampled besides the frame itself
    /// ([`Photometric::draw`]; 0 = the frames as they are).
    pub augment: usize,
    /// What the net is trained to see ([`goji_core::exposure`]): raw bytes, gain- or
    /// affine-normalised frames; the blob says so, and the detector then maps every frame the
    /// same way.
    pub input: InputMode,
    /// Seed of every random choice.
    pub seed: u64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            epochs: 30,
            learning_rate: 0.02,
            momentum: 0.9,
            pixels_per_image: 2000,
            balanced: true,
            augment: 0,
            input: InputMode::Affine,
            seed: 1,
        }
    }
}

impl TrainOptions {
    /// Rejects options that cannot train (zero epochs, a non-finite or absurd rate, …).
    pub fn validate(&self) -> Result<(), ToolError> {
        let bad = |m: &str| Err(ToolError::Option(m.to_string()));
        if self.epochs == 0 || self.epochs > 100_000 {
            return bad("--epochs must be in [1, 100000]");
        }
        if !(self.learning_rate.is_finite()
            && self.learning_rate > 0.0
            && self.learning_rate <= 10.0)
        {
            return bad("--learning-rate must be in (0, 10]");
        }
        if !(self.momentum.is_finite() && (0.0..1.0).contains(&self.momentum)) {
            return bad("--momentum must be in [0, 1)");
        }
        if self.pixels_per_image == 0 || self.pixels_per_image > 1_000_000 {
            return bad("--pixels-per-image must be in [1, 1000000]");
        }
        if self.augment > 100 {
            return bad("--augment must be in [0, 100]");
        }
        Ok(())
    }
}

/// The frame as a core view (checked geometry), naming the file on error.
pub fn frame_view(l: &Labelled) -> Result<FrameView<'_>, ToolError> {
    FrameView::new(&l.rgb.data, l.rgb.width, l.rgb.height)
        .map_err(|e| ToolError::core(&l.files.image, e))
}

/// Samples `count` pixels of one labelled frame into `out`. Balanced: `count/2` plant and the rest
/// soil, each uniformly with replacement from that class (all from the other class if one is
/// empty); else uniformly from the frame. The samples carry the frame's map for `input`.
pub fn sample_frame(
    frame: &FrameView,
    plant: &[bool],
    count: usize,
    (balanced, input): (bool, InputMode),
    rng: &mut Rng,
    out: &mut Vec<Sample>,
) {
    let w = frame.width();
    let n = frame.geometry().pixels().min(plant.len());
    let norm = normalisation(frame, input);
    let push = |i: usize, out: &mut Vec<Sample>| {
        out.push(Sample {
            inputs: neighbourhood(frame, i % w, i / w),
            plant: plant.get(i).copied().unwrap_or(false),
            norm,
        });
    };
    if n == 0 {
        return;
    }
    if !balanced {
        for _ in 0..count {
            push(rng.below(n as u64) as usize, out);
        }
        return;
    }
    let (p, s): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| plant[i]);
    let half = count / 2;
    for (class, k) in [(&p, half), (&s, count - half)] {
        let pool = if class.is_empty() {
            if p.is_empty() { &s } else { &p }
        } else {
            class
        };
        for _ in 0..k {
            push(pool[rng.below(pool.len() as u64) as usize], out);
        }
    }
}

/// Samples every frame in order with one generator derived from `opts.seed`, then each of its
/// `opts.augment` changed copies (drawn from a second generator, so `augment = 0` samples exactly
/// what it did before augmentation existed).
pub fn sample_frames(frames: &[Labelled], opts: &TrainOptions) -> Result<Vec<Sample>, ToolError> {
    let mut rng = Rng::new(opts.seed ^ 0x5341_4d50_4c45); // "SAMPLE"
    let mut aug = Rng::new(opts.seed ^ 0x0041_5547_4d45_4e54); // "AUGMENT"
    let mut out = Vec::with_capacity(frames.len() * opts.pixels_per_image * (1 + opts.augment));
    for l in frames {
        let view = frame_view(l)?;
        sample_frame(
            &view,
            &l.plant,
            opts.pixels_per_image,
            (opts.balanced, opts.input),
            &mut rng,
            &mut out,
        );
        for _ in 0..opts.augment {
            let change = Photometric::draw(&mut aug);
            let data = change.apply(&l.rgb.data, &mut aug);
            let copy = FrameView::new(&data, l.rgb.width, l.rgb.height)
                .map_err(|e| ToolError::core(&l.files.image, e))?;
            sample_frame(
                &copy,
                &l.plant,
                opts.pixels_per_image,
                (opts.balanced, opts.input),
                &mut rng,
                &mut out,
            );
        }
    }
    Ok(out)
}

fn sigmoid(z: f32) -> f32 {
    1.0 / (1.0 + libm::expf(-z))
}

/// Fresh weights: uniform in ±1/√fan-in, biases zero (seeded).
pub fn initial_net(rng: &mut Rng) -> FloatWeights {
    let mut net = FloatWeights::default();
    let s1 = 1.0 / (INPUTS as f32).sqrt();
    for w in net.w1.iter_mut().flatten() {
        *w = (2.0 * rng.f32() - 1.0) * s1;
    }
    let s2 = 1.0 / (HIDDEN as f32).sqrt();
    for w in net.w2.iter_mut() {
        *w = (2.0 * rng.f32() - 1.0) * s2;
    }
    net
}

/// Mean loss `½(d − o)²` of `net` over `samples`.
pub fn mean_loss(net: &FloatWeights, samples: &[Sample]) -> f32 {
    let total: f64 = samples
        .iter()
        .map(|s| {
            let o = net.forward_normalised(&s.inputs, s.norm.gain(), s.norm.offset());
            let d = if s.plant { 1.0 } else { 0.0 };
            f64::from(0.5 * (d - o) * (d - o))
        })
        .sum();
    (total / samples.len().max(1) as f64) as f32
}

/// Trains a fresh net on `samples`; `on_epoch(epoch, mean_loss)` after each epoch (the mean of
/// the per-sample losses seen during that epoch, before each update). Returns the weights and the
/// per-epoch losses.
pub fn train(
    samples: &[Sample],
    opts: &TrainOptions,
    mut on_epoch: impl FnMut(usize, f32),
) -> Result<(FloatWeights, Vec<f32>), ToolError> {
    opts.validate()?;
    if samples.is_empty() {
        return Err(ToolError::Option("no training samples".into()));
    }
    let mut rng = Rng::new(opts.seed ^ 0x0054_5241_494e); // "TRAIN"
    let mut net = initial_net(&mut rng);
    let mut vel = FloatWeights::default();
    let mut order: Vec<usize> = (0..samples.len()).collect();
    let mut losses = Vec::with_capacity(opts.epochs);
    let (lr, mu) = (opts.learning_rate, opts.momentum);
    let mut hidden = [0f32; HIDDEN];
    for epoch in 0..opts.epochs {
        for i in (1..order.len()).rev() {
            let j = rng.below(i as u64 + 1) as usize;
            order.swap(i, j);
        }
        let mut total = 0f64;
        for &i in &order {
            let s = &samples[i];
            let x = FloatWeights::normalised_inputs(&s.inputs, s.norm.gain(), s.norm.offset());
            let mut z2 = net.b2;
            for ((h, (row, &b)), &w2) in hidden
                .iter_mut()
                .zip(net.w1.iter().zip(&net.b1))
                .zip(&net.w2)
            {
                let z = row.iter().zip(&x).fold(b, |a, (&w, &v)| a + w * v);
                *h = sigmoid(z);
                z2 += w2 * *h;
            }
            let o = sigmoid(z2);
            let d = if s.plant { 1.0 } else { 0.0 };
            total += f64::from(0.5 * (d - o) * (d - o));
            // dE/dz2 for E = ½(d − o)², o = σ(z2).
            let delta_o = (o - d) * o * (1.0 - o);
            // One index walks seven parallel arrays (weights, velocities, activations).
            #[allow(clippy::needless_range_loop)]
            for j in 0..HIDDEN {
                let h = hidden[j];
                // Back-propagate through the weight as it was in the forward pass.
                let delta_h = delta_o * net.w2[j] * h * (1.0 - h);
                vel.w2[j] = mu * vel.w2[j] - lr * delta_o * h;
                net.w2[j] += vel.w2[j];
                for ((v, w), &xk) in vel.w1[j].iter_mut().zip(net.w1[j].iter_mut()).zip(&x) {
                    *v = mu * *v - lr * delta_h * xk;
                    *w += *v;
                }
                vel.b1[j] = mu * vel.b1[j] - lr * delta_h;
                net.b1[j] += vel.b1[j];
            }
            vel.b2 = mu * vel.b2 - lr * delta_o;
            net.b2 += vel.b2;
        }
        let mean = (total / samples.len() as f64) as f32;
        if !mean.is_finite() {
            return Err(ToolError::Option(format!(
                "training diverged at epoch {} (loss {mean}); lower --learning-rate",
                epoch + 1
            )));
        }
        losses.push(mean);
        on_epoch(epoch, mean);
    }
    Ok((net, losses))
}

/// The trained float net in the detector's fixed-point form, marked with the input mode
/// `opts.input` trained it on (the blob `goji train` writes).
pub fn quantise_trained(
    net: &FloatWeights,
    opts: &TrainOptions,
) -> Result<Weights, goji_core::Error> {
    Ok(Weights::quantise(net)?.with_input_mode(opts.input))
}

/// The float net's grey image: `round(255·o)` per pixel, on the frame mapped for `input` as the
/// detector maps it.
pub fn float_grey(net: &FloatWeights, frame: &FrameView, input: InputMode) -> Vec<u8> {
    let (w, h) = (frame.width(), frame.height());
    let n = normalisation(frame, input);
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let o = net.forward_normalised(&neighbourhood(frame, x, y), n.gain(), n.offset());
            out.push((o * 255.0).round().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

/// The fixed-point net's grey image (the detector's own kernel, every pixel).
pub fn fixed_grey(weights: &Weights, frame: &FrameView) -> Result<Vec<u8>, goji_core::Error> {
    let mut out = vec![0u8; frame.geometry().pixels()];
    segment(weights, frame, Subsample::Full, &mut out)?;
    Ok(out)
}

/// A bool mask as a core [`Mask`].
pub fn to_mask(geometry: Geometry, plant: &[bool]) -> Mask {
    let mut m = Mask::new(geometry);
    let w = geometry.width();
    for (i, &p) in plant.iter().enumerate().take(geometry.pixels()) {
        if p {
            m.set(i % w, i / w, true);
        }
    }
    m
}

/// Eq. 4: `1 − Σ(truth XOR otsu(grey)) / pixels`, with the detector's Otsu threshold.
pub fn precision_of_grey(grey: &[u8], truth: &Mask) -> Result<f64, goji_core::Error> {
    let g = truth.geometry();
    let t = otsu::otsu(&otsu::histogram(grey));
    let mut m = Mask::new(g);
    otsu::threshold(grey, t.threshold, &mut m)?;
    let diff = m.count_diff(truth)?;
    Ok(1.0 - f64::from(diff) / g.pixels() as f64)
}

/// Precision of the float net and of its fixed-point form on one frame, plus the largest grey
/// difference between the two over the frame's pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct FramePrecision {
    /// The frame's name.
    pub name: String,
    /// Eq. 4 with the f32 net.
    pub float: f64,
    /// Eq. 4 with the fixed-point net.
    pub fixed: f64,
    /// max |fixed grey − float grey| over the frame.
    pub max_grey_diff: u8,
}

/// Measures [`FramePrecision`] on every frame.
pub fn compare_precision(
    net: &FloatWeights,
    weights: &Weights,
    frames: &[Labelled],
) -> Result<Vec<FramePrecision>, ToolError> {
    frames
        .iter()
        .map(|l| {
            let view = frame_view(l)?;
            let truth = to_mask(view.geometry(), &l.plant);
            let fg = float_grey(net, &view, weights.input_mode());
            let qg = fixed_grey(weights, &view).map_err(|e| ToolError::core(&l.files.image, e))?;
            let max_grey_diff = fg.iter().zip(&qg).map(|(a, b)| a.abs_diff(*b)).max();
            let err = |e| ToolError::core(&l.files.image, e);
            Ok(FramePrecision {
                name: l.files.name.clone(),
                float: precision_of_grey(&fg, &truth).map_err(err)?,
                fixed: precision_of_grey(&qg, &truth).map_err(err)?,
                max_grey_diff: max_grey_diff.unwrap_or(0),
            })
        })
        .collect()
}

/// Largest `|classify(w, x) − round(255·f(x))|` over the samples' inputs.
pub fn max_quantisation_error(net: &FloatWeights, weights: &Weights, samples: &[Sample]) -> u8 {
    // The sample's own map on both sides (the identity for raw training). Samples come frame by
    // frame, so the mapped net is rebuilt only when the map changes, not per sample.
    let mut scaled: Option<(Normalisation, Weights)> = None;
    samples
        .iter()
        .map(|s| {
            let f = (net.forward_normalised(&s.inputs, s.norm.gain(), s.norm.offset()) * 255.0)
                .round()
                .clamp(0.0, 255.0) as u8;
            let w = match &scaled {
                Some((n, w)) if *n == s.norm => w,
                _ => &scaled.insert((s.norm, weights.normalised(s.norm))).1,
            };
            classify(w, &s.inputs).abs_diff(f)
        })
        .max()
        .unwrap_or(0)
}
