//! A bounded record of a run's shapes, for pictures and the report page: the shape at the start,
//! every `duration / (cap - 1)` of simulated time (sampled from the steps, whatever the run's
//! own output interval), and at the end. Should the record fill (a run longer than it was told),
//! every other frame is dropped and the spacing doubles, so it never holds more than `cap`.

use super::{Observer, Shape, StateView, StepRecord};

/// The shapes of a run at evenly spaced times, at most `cap` of them (the first and the last
/// kept).
#[derive(Clone, Debug)]
pub struct Frames {
    cap: usize,
    interval: f64,
    next: f64,
    kept: Vec<Shape>,
    latest: Option<Shape>,
}

impl Frames {
    /// An empty record of at most `cap` frames (at least 3) over a run of `duration` s.
    pub fn new(duration: f64, cap: usize) -> Self {
        let cap = cap.max(3);
        let interval = (duration / (cap - 2) as f64).max(f64::MIN_POSITIVE);
        Self { cap, interval, next: interval, kept: Vec::new(), latest: None }
    }

    fn keep(&mut self, shape: Shape) {
        self.kept.push(shape);
        if self.kept.len() >= self.cap {
            // Frames 0, 2, 4, ... stay: the spacing doubles and stays even.
            let mut k = 0;
            self.kept.retain(|_| {
                k += 1;
                (k - 1) % 2 == 0
            });
            self.interval *= 2.0;
        }
    }

    /// The frames kept, in time order, the run's last shape last.
    pub fn into_shapes(self) -> Vec<Shape> {
        let mut v = self.kept;
        if let Some(l) = self.latest {
            if v.last().is_none_or(|k| l.t > k.t) {
                v.push(l);
            }
        }
        v
    }
}

impl Observer for Frames {
    fn on_step(&mut self, record: &StepRecord, state: &StateView<'_>) {
        if !self.kept.is_empty() && record.t >= self.next - 1e-9 * self.interval {
            self.keep(state.shape(record.t));
            self.latest = None;
            self.next = ((record.t / self.interval + 1e-9).floor() + 1.0) * self.interval;
        }
    }

    /// The start's shape and the latest output's (the run's last shape is offered last).
    fn on_shape(&mut self, shape: &Shape) {
        if self.kept.is_empty() {
            self.kept.push(shape.clone());
        } else if self.kept.last().is_some_and(|k| shape.t > k.t) {
            self.latest = Some(shape.clone());
        }
    }
}
