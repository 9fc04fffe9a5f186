//! The window of recent episodes both stages report on (rsl_rl's `rewbuffer`/`lenbuffer`):
//! the last [`EPISODE_WINDOW`] episodes that ended in the chunks learned from.

use std::collections::VecDeque;

use vms_proto::EpisodeEnd;

/// Episodes kept.
pub const EPISODE_WINDOW: usize = 100;

/// One finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// Σ r over the episode.
    pub episode_return: f64,
    /// Policy steps.
    pub length: u32,
    /// Ended by time-out (the clip's end), not a fall.
    pub timeout: bool,
}

impl From<&EpisodeEnd> for Episode {
    fn from(e: &EpisodeEnd) -> Episode {
        Episode {
            episode_return: e.episode_return,
            length: e.length,
            timeout: !e.terminated,
        }
    }
}

/// The last episodes, oldest first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodeWindow(VecDeque<Episode>);

impl EpisodeWindow {
    /// A window holding `episodes` (a resumed run's), the newest kept.
    pub fn of(episodes: impl IntoIterator<Item = Episode>) -> EpisodeWindow {
        let mut w = EpisodeWindow::default();
        w.extend(episodes);
        w
    }

    /// Adds episodes, dropping the oldest beyond the window.
    pub fn extend(&mut self, episodes: impl IntoIterator<Item = Episode>) {
        for e in episodes {
            self.0.push_back(e);
            if self.0.len() > EPISODE_WINDOW {
                self.0.pop_front();
            }
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = &Episode> {
        self.0.iter()
    }

    fn mean(&self, f: impl Fn(&Episode) -> f64) -> Option<f64> {
        (!self.0.is_empty()).then(|| self.0.iter().map(f).sum::<f64>() / self.0.len() as f64)
    }

    /// Mean return (None before any episode ended).
    pub fn mean_return(&self) -> Option<f64> {
        self.mean(|e| e.episode_return)
    }

    /// Mean length in policy steps.
    pub fn mean_length(&self) -> Option<f64> {
        self.mean(|e| e.length as f64)
    }

    /// Fraction that ended by time-out (what the penalty curriculum follows).
    pub fn timeout_fraction(&self) -> Option<f64> {
        self.mean(|e| e.timeout as u8 as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_keeps_the_newest_and_averages_them() {
        let ep = |r: f64, timeout: bool| Episode {
            episode_return: r,
            length: r as u32,
            timeout,
        };
        let mut w = EpisodeWindow::default();
        assert_eq!(w.mean_return(), None);
        w.extend((0..EPISODE_WINDOW + 10).map(|i| ep(i as f64, i % 2 == 0)));
        assert_eq!(w.iter().count(), EPISODE_WINDOW);
        assert_eq!(w.iter().next().unwrap().episode_return, 10.0);
        // 10 … 109: mean 59.5; half ended by time-out.
        assert_eq!(w.mean_return(), Some(59.5));
        assert_eq!(w.mean_length(), Some(59.5));
        assert_eq!(w.timeout_fraction(), Some(0.5));
    }
}
