//! What every run of the on-policy loop writes, once for `vms train`, `vms distill` and the
//! learner service: `metrics.csv` (appended to on a resume), TensorBoard scalars, a checkpoint
//! every `save_every` iterations (never at the last one: the run's final state is saved once,
//! by [`Outputs::finish`]), and a progress callback that gets each iteration with the files
//! just saved (the CLI draws its bar and log line, the service reports progress and uploads
//! the checkpoint).

use std::path::{Path, PathBuf};

use crate::batch::BatchAssembler;
use crate::error::LearnerError;
use crate::stats::{DistillStats, IterationStats, MetricsCsv};
use crate::tensorboard::SummaryWriter;
use crate::train_loop::{Hooks, Stage};

/// What the outputs write of a stage's iteration figures.
pub trait Figures: Clone {
    /// The row of `metrics.csv`.
    fn write_row(&self, csv: &mut MetricsCsv) -> Result<(), LearnerError>;
    /// The TensorBoard scalars.
    fn scalars(&self) -> Vec<(String, f64)>;
    /// Iterations done.
    fn iteration(&self) -> usize;
}

impl Figures for IterationStats {
    fn write_row(&self, csv: &mut MetricsCsv) -> Result<(), LearnerError> {
        csv.write(self)
    }
    fn scalars(&self) -> Vec<(String, f64)> {
        IterationStats::scalars(self)
    }
    fn iteration(&self) -> usize {
        self.iteration
    }
}

impl Figures for DistillStats {
    fn write_row(&self, csv: &mut MetricsCsv) -> Result<(), LearnerError> {
        csv.write_distill(self)
    }
    fn scalars(&self) -> Vec<(String, f64)> {
        DistillStats::scalars(self)
    }
    fn iteration(&self) -> usize {
        self.iteration
    }
}

/// One iteration, as the progress callback sees it.
pub struct Iteration<'b, S: Stage> {
    pub stats: &'b S::Stats,
    pub stage: &'b S,
    pub batches: &'b BatchAssembler<S::Chunk>,
    /// The checkpoint's files written after this iteration, the JSON last (the order in which
    /// to copy them), when it was a save iteration.
    pub saved: Option<Vec<PathBuf>>,
}

type Progress<'a, S> = Box<dyn FnMut(Iteration<'_, S>) -> Result<(), LearnerError> + 'a>;
type Idle<'a, S> = Box<dyn FnMut(&BatchAssembler<<S as Stage>::Chunk>) + 'a>;

/// A run's outputs in `dir`.
pub struct Outputs<'a, S: Stage> {
    dir: PathBuf,
    csv: MetricsCsv,
    tb: SummaryWriter,
    save_every: usize,
    iterations: usize,
    /// Names the run in log lines (the job id, `train`, `distill`).
    label: String,
    progress: Progress<'a, S>,
    idle: Option<Idle<'a, S>>,
    /// The last iteration's figures.
    pub last: Option<S::Stats>,
}

impl<'a, S: Stage> Outputs<'a, S> {
    /// Outputs in `dir` of a run to `iterations` (appending to `metrics.csv` when `append`: a
    /// resumed run), saving every `save_every` iterations, calling `progress` after each.
    pub fn create(
        dir: &Path,
        label: &str,
        append: bool,
        save_every: usize,
        iterations: usize,
        progress: impl FnMut(Iteration<'_, S>) -> Result<(), LearnerError> + 'a,
    ) -> Result<Outputs<'a, S>, LearnerError> {
        std::fs::create_dir_all(dir).map_err(|source| LearnerError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(Outputs {
            dir: dir.to_path_buf(),
            csv: MetricsCsv::create(&dir.join("metrics.csv"), append)?,
            tb: SummaryWriter::create(dir)?,
            save_every: save_every.max(1),
            iterations,
            label: label.to_string(),
            progress: Box::new(progress),
            idle: None,
            last: None,
        })
    }

    /// Calls `f` while the loop waits for chunks (the service keeps its metrics current).
    pub fn on_idle(mut self, f: impl FnMut(&BatchAssembler<S::Chunk>) + 'a) -> Self {
        self.idle = Some(Box::new(f));
        self
    }

    /// Saves the run's final state (`dir/model_<iteration>`, whether the budget was spent or
    /// the run stopped); its base and files, the JSON last.
    pub fn finish(&mut self, stage: &S) -> Result<(PathBuf, Vec<PathBuf>), LearnerError> {
        stage.save(&self.dir)
    }

    /// `metrics.csv` and the TensorBoard event file.
    pub fn files(&self) -> Vec<PathBuf> {
        vec![self.dir.join("metrics.csv"), self.tb.path().to_path_buf()]
    }
}

impl<S: Stage> Hooks<S> for Outputs<'_, S>
where
    S::Stats: Figures,
{
    fn on_iteration(
        &mut self,
        stats: &S::Stats,
        stage: &S,
        batches: &BatchAssembler<S::Chunk>,
    ) -> Result<(), LearnerError> {
        stats.write_row(&mut self.csv)?;
        self.tb
            .add_scalars(stats.iteration() as i64, &stats.scalars())?;
        let i = stage.iteration();
        let saved = match i.is_multiple_of(self.save_every) && i < self.iterations {
            true => Some(stage.save(&self.dir)?.1),
            false => None,
        };
        self.last = Some(stats.clone());
        (self.progress)(Iteration {
            stats,
            stage,
            batches,
            saved,
        })
    }

    fn on_refused(&mut self, why: &str) {
        tracing::warn!(run = %self.label, "chunk dropped: {why}");
    }

    fn idle(&mut self, _stage: &S, batches: &BatchAssembler<S::Chunk>) {
        if let Some(f) = &mut self.idle {
            f(batches);
        }
    }
}
