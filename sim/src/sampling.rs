//! Adaptive episode starts (`[env.sampling] adaptive = true`; the rule is documented on
//! `vms_config::MotionSampling`): time bins over every clip's possible start frames, a running
//! failure count per bin, spread backwards by a kernel and mixed with the uniform law. The
//! vectorized env owns one sampler, records its envs' terminations into it after each step
//! (in env order, so that results do not depend on the thread count) and draws the restarts
//! from it.

use vms_config::MotionSampling;

use crate::env::Reference;

/// One clip's bins.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ClipBins {
    /// Index of its first bin in the flat bin list.
    first: usize,
    bins: usize,
    /// Possible start frames 0 … starts − 1 (a start leaves at least one step).
    starts: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct MotionSampler {
    config: MotionSampling,
    /// Frames per bin.
    bin_frames: usize,
    clips: Vec<ClipBins>,
    /// EMA of terminations per bin.
    fail: Vec<f64>,
    /// Terminations per bin in the current step.
    pending: Vec<f64>,
    /// The uniform law per bin: 1/M per clip, spread over its bins by their length.
    uniform: Vec<f64>,
    /// Cumulative sampling probabilities per bin.
    cdf: Vec<f64>,
}

impl MotionSampler {
    /// Bins for `refs` (50 Hz clips; `policy_dt` is the step the frames advance by).
    pub fn new(refs: &[Reference], config: &MotionSampling, policy_dt: f64) -> MotionSampler {
        let bin_frames = ((config.bin_s / policy_dt).round() as usize).max(1);
        let m = refs.len().max(1) as f64;
        let mut clips = Vec::with_capacity(refs.len());
        let mut uniform = Vec::new();
        for r in refs {
            let starts = r.clip.frames().saturating_sub(2).max(1);
            let bins = starts.div_ceil(bin_frames);
            clips.push(ClipBins {
                first: uniform.len(),
                bins,
                starts,
            });
            for b in 0..bins {
                let len = (starts - b * bin_frames).min(bin_frames);
                uniform.push(len as f64 / starts as f64 / m);
            }
        }
        let n = uniform.len();
        let mut s = MotionSampler {
            config: config.clone(),
            bin_frames,
            clips,
            fail: vec![0.0; n],
            pending: vec![0.0; n],
            uniform,
            cdf: Vec::new(),
        };
        s.refresh();
        s
    }

    fn bin_of(&self, motion: usize, frame: usize) -> Option<usize> {
        let c = self.clips.get(motion)?;
        Some(c.first + (frame / self.bin_frames).min(c.bins - 1))
    }

    /// An episode of `motion` terminated at reference frame `frame`.
    pub fn record_failure(&mut self, motion: usize, frame: usize) {
        if let Some(b) = self.bin_of(motion, frame) {
            self.pending[b] += 1.0;
        }
    }

    /// Folds this step's terminations into the running counts:
    /// fail ← (1 − ema) · fail + ema · terminations.
    pub fn end_step(&mut self) {
        let a = self.config.ema;
        let any = self.pending.iter().any(|&p| p > 0.0);
        for (f, p) in self.fail.iter_mut().zip(self.pending.iter_mut()) {
            *f = (1.0 - a) * *f + a * *p;
            *p = 0.0;
        }
        // Without terminations every count decays by the same factor and the normalized law
        // stays what it was: the CDF needs no rebuild.
        if any {
            self.refresh();
        }
    }

    /// The sampling probability of every bin (clips in order, bins in time order).
    pub fn probabilities(&self) -> Vec<f64> {
        let mut last = 0.0;
        self.cdf
            .iter()
            .map(|&c| {
                let p = c - last;
                last = c;
                p
            })
            .collect()
    }

    /// Per clip, the probability that an episode starts in it.
    pub fn motion_weights(&self) -> Vec<f64> {
        let p = self.probabilities();
        self.clips
            .iter()
            .map(|c| p[c.first..c.first + c.bins].iter().sum())
            .collect()
    }

    fn refresh(&mut self) {
        let n = self.fail.len();
        let mut spread = vec![0.0; n];
        for c in &self.clips {
            for b in 0..c.bins {
                let mut w = 1.0;
                for k in 0..=self.config.kernel_bins {
                    if b + k >= c.bins {
                        break;
                    }
                    spread[c.first + b] += w * self.fail[c.first + b + k];
                    w *= self.config.kernel_decay;
                }
            }
        }
        let total: f64 = spread.iter().sum();
        let floor = if total > 0.0 { self.config.floor } else { 1.0 };
        let mut acc = 0.0;
        self.cdf = (0..n)
            .map(|b| {
                let adaptive = if total > 0.0 { spread[b] / total } else { 0.0 };
                acc += (1.0 - floor) * adaptive + floor * self.uniform[b];
                acc
            })
            .collect();
    }

    /// The (clip, start frame) for two uniform numbers in [0, 1): the first picks the bin, the
    /// second the frame inside it.
    pub fn sample(&self, u_bin: f64, u_frame: f64) -> (usize, usize) {
        let total = self.cdf.last().copied().unwrap_or(1.0);
        let target = u_bin * total;
        let b = self
            .cdf
            .partition_point(|&c| c <= target)
            .min(self.cdf.len().saturating_sub(1));
        let clip = self
            .clips
            .partition_point(|c| c.first + c.bins <= b)
            .min(self.clips.len().saturating_sub(1));
        let c = &self.clips[clip];
        let lo = (b - c.first) * self.bin_frames;
        let len = (c.starts - lo).min(self.bin_frames);
        let frame = lo + ((u_frame * len as f64) as usize).min(len - 1);
        (clip, frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vms_motion::clip::MotionClip;

    fn refs(frames: &[usize]) -> Vec<Reference> {
        let robot = vms_robot::Robot::g1();
        frames
            .iter()
            .enumerate()
            .map(|(i, &f)| {
                let spec = &vms_motion::builtin::catalog()[0];
                let mut c: MotionClip = vms_motion::builtin::generate(spec, robot).unwrap();
                c.name = format!("clip{i}");
                c.root_pos.truncate(f);
                c.root_rot.truncate(f);
                c.q.truncate(f);
                if let Some(k) = c.contacts.as_mut() {
                    k.truncate(f);
                }
                Reference::new(c, robot)
            })
            .collect()
    }

    #[test]
    fn uniform_until_a_failure_then_biased_before_it_with_a_floor() {
        let r = refs(&[102, 52]);
        let cfg = MotionSampling {
            adaptive: true,
            ema: 0.5,
            ..MotionSampling::default()
        };
        let mut s = MotionSampler::new(&r, &cfg, 0.02);
        // 100 and 50 start frames: 2 + 1 bins of 50 frames; 1/2 per clip.
        let p = s.probabilities();
        assert_eq!(p.len(), 3);
        for (x, want) in p.iter().zip([0.25, 0.25, 0.5]) {
            assert!((x - want).abs() < 1e-12, "{p:?}");
        }
        // Falls in the second bin of clip 0 (frames 50–99).
        s.record_failure(0, 75);
        s.record_failure(0, 60);
        s.end_step();
        let p = s.probabilities();
        let w = s.motion_weights();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // The kernel puts weight on the failing bin and the one before it; the floor keeps
        // clip 1 at 10 % of its uniform share.
        assert!(p[1] > p[0] && p[0] > 0.25 * 0.1, "{p:?}");
        assert!((p[2] - 0.1 * 0.5).abs() < 1e-12, "{p:?}");
        assert!(
            (w[0] - 0.95).abs() < 1e-12 && (w[1] - 0.05).abs() < 1e-12,
            "{w:?}"
        );
        // Draws land in the right clip and bin, on valid start frames.
        assert_eq!(s.sample(0.0, 0.0), (0, 0));
        let (c, f) = s.sample(p[0] + 0.5 * p[1], 0.999);
        assert_eq!((c, f), (0, 99));
        let (c, f) = s.sample(0.999_999, 0.5);
        assert_eq!(c, 1);
        assert!(f < 50);
        // Without new failures the counts decay but the law stays.
        s.end_step();
        assert!(s.fail[1] < 1.0 && s.fail[1] > 0.0);
        assert_eq!(s.probabilities(), p);
        // A failure past the last start frame counts in the clip's last bin.
        s.record_failure(1, 51);
        assert_eq!(s.pending[2], 1.0);
    }
}
