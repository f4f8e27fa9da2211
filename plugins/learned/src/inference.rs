//! A node's model: loaded and checked when the tree loads, run from its ticks.
//!
//! A run goes inside the tick when the warm-up inference at load was fast enough
//! (`inline_below_ms`), else on a worker thread: the node returns RUNNING on the tick
//! that starts it, however fast it is, so it behaves the same from run to run, and reads
//! the result on a later tick. A halt asks ONNX Runtime to stop the run and does not wait.

use std::sync::Arc;

use ort::session::RunOptions;
use tines_sdk::ports::PortType;
use tines_sdk::prelude::*;

use crate::model::{Expect, Model};

/// The `threads` port of every model node.
pub fn threads_port(d: &mut Declare) -> Input<i64> {
    d.input::<i64>("threads")
        .default(1)
        .doc("ONNX Runtime intra-op threads")
}

/// The `inline_below_ms` port of the nodes that may run their model on a worker.
pub fn inline_below_port(d: &mut Declare) -> Input<f64> {
    d.input::<f64>("inline_below_ms").default(2.0).doc("run inside the tick if the warm-up inference at load took less than this (ms), else on a worker thread (RUNNING until done); 0 = always a worker")
}

/// Loads the model the literal `model` port names (relative to the tree file) with the
/// `threads` port's intra-op threads, checked against `inputs` (all required) and
/// `outputs`.
pub fn load_model(
    init: &Init,
    model: Input<String>,
    threads: Input<i64>,
    inputs: &[Expect],
    outputs: &[Expect],
) -> Result<Arc<Model>, NodeError> {
    let file = literal_string(init, model)?;
    let threads = literal_threads(init, threads)?;
    let required: Vec<&str> = inputs.iter().map(|i| i.name).collect();
    let path = init.resolve_path(&file);
    Ok(Arc::new(Model::load(
        &path, threads, inputs, &required, "", outputs,
    )?))
}

/// A port read when the tree loads, so it must be a literal (or left at its default).
pub fn literal<T: PortType>(init: &Init, port: Input<T>) -> Result<T::View<'_>, NodeError> {
    match init.literal(port)? {
        Some(v) => Ok(v),
        None => fail!(
            "port `{}` must be a literal (it is read when the tree loads)",
            port.name()
        ),
    }
}

/// A string port that must be a literal (it is read when the tree loads).
pub fn literal_string(init: &Init, port: Input<String>) -> Result<String, NodeError> {
    match init.literal(port)? {
        Some(s) => Ok(s.to_string()),
        None => fail!(
            "port `{}` must be a literal string (it is read when the tree loads)",
            port.name()
        ),
    }
}

/// The `threads` port: ONNX Runtime's intra-op threads, 1 to 64.
pub fn literal_threads(init: &Init, port: Input<i64>) -> Result<usize, NodeError> {
    let threads = literal(init, port)?;
    if !(1..=64).contains(&threads) {
        fail!("port `threads` is {threads}; expected 1 to 64");
    }
    Ok(threads as usize)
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
