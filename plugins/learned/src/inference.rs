//! A node's model: loaded and checked when the tree loads, run from its ticks.
//!
//! A run goes inside the tick when the warm-up inference at load was fast enough
//! (`inline_below_ms`), else on a worker thread: the node returns RUNNING on the tick
//! that starts it, however fast it is, so it behaves the same from run to run, and reads
//! the result on a later tick. A halt asks ONNX Runtime to stop the run and does not wait.

use std::sync::Arc;

use ort::session::RunOptions;
use tines_sdk::prelude::*;

use crate::model::{Expect, Model};

/// Loads the model named by the literal `model` port with the `threads` port's intra-op
/// threads, checked against `inputs` (all required) and `outputs`.
pub fn load_model(
    init: &Init,
    model_port: u32,
    threads_port: u32,
    inputs: &[Expect],
    outputs: &[Expect],
) -> Result<Arc<Model>, String> {
    let Some(file) = init.literal_str(model_port) else {
        return Err(
            "port `model` must be a literal string (it is loaded and checked when the tree loads)"
                .into(),
        );
    };
    let threads = init.literal_int(threads_port).unwrap_or(1);
    if !(1..=64).contains(&threads) {
        return Err(format!("port `threads` is {threads}; expected 1 to 64"));
    }
    let required: Vec<&str> = inputs.iter().map(|i| i.name).collect();
    Ok(Arc::new(Model::load(
        &init.resolve_path(&file),
        threads as usize,
        inputs,
        &required,
        "",
        outputs,
    )?))
}

/// Where a run stands.
pub enum Progress<T> {
    Running,
    Done(Result<T, String>),
}

struct Job<T: Send + 'static> {
    task: Task<Result<T, String>>,
    options: Arc<RunOptions>,
}

/// At most one run at a time, inline or on a worker.
pub struct Inference<T: Send + 'static> {
    inline: bool,
    job: Option<Job<T>>,
}

impl<T: Send + 'static> Inference<T> {
    /// `inline`: runs go inside the tick.
    pub fn new(inline: bool) -> Self {
        Inference { inline, job: None }
    }

    /// Whether a worker's run is under way (poll it rather than start another).
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Starts `run` with fresh run options: inline it is done at once, else it goes to a
    /// worker named `name`.
    pub fn start(
        &mut self,
        name: &str,
        run: impl FnOnce(&RunOptions) -> Result<T, String> + Send + 'static,
    ) -> Progress<T> {
        let options = match RunOptions::new() {
            Ok(o) => Arc::new(o),
            Err(e) => return Progress::Done(Err(format!("ONNX Runtime: {e}"))),
        };
        if self.inline {
            return Progress::Done(run(&options));
        }
        let opts = options.clone();
        let task = Task::spawn(name, move |_cancel| run(&opts));
        self.job = Some(Job { task, options });
        Progress::Running
    }

    /// The worker's run, once it is over.
    pub fn poll(&mut self) -> Progress<T> {
        let Some(job) = self.job.as_mut() else {
            return Progress::Done(Err("no inference was started".into()));
        };
        let r = match job.task.poll() {
            Poll::Pending => return Progress::Running,
            Poll::Ready(r) => r,
            Poll::Panicked(m) => Err(format!("inference panicked: {m}")),
        };
        self.job = None;
        Progress::Done(r)
    }

    /// Asks ONNX Runtime to stop the run, and does not wait: the result is dropped.
    pub fn halt(&mut self) {
        if let Some(mut job) = self.job.take() {
            let _ = job.options.terminate();
            job.task.cancel();
        }
    }
}
