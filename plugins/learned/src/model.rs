//! Loading an ONNX model and checking it against a node's contract when the tree loads.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use ort::session::builder::GraphOptimizationLevel;
use ort::session::{RunOptions, Session};
use ort::value::{Outlet, Tensor, TensorElementType};

/// One tensor the contract names: its name and shape; `None` for the batch axis, which
/// may be dynamic (any symbolic or unknown size) or exactly 1.
#[derive(Clone, Copy, Debug)]
pub struct Expect {
    pub name: &'static str,
    /// Sizes after the batch axis.
    pub dims: &'static [i64],
}

impl Expect {
    pub fn describe(&self) -> String {
        let rest: Vec<String> = self.dims.iter().map(|d| d.to_string()).collect();
        format!("`{}` float32 [N, {}] (N dynamic or 1)", self.name, rest.join(", "))
    }

    /// Checks one input or output against this expectation.
    fn check(&self, o: &Outlet, what: &str, file: &Path) -> Result<(), String> {
        let ty = o.dtype();
        let bad = |got: String| format!("model {}: {what} `{}` is {got}, expected {}", file.display(), self.name, self.describe());
        let Some(elem) = ty.tensor_type() else {
            return Err(bad(format!("not a tensor ({ty:?})")));
        };
        let shape = ty.tensor_shape().map(|s| s.to_vec()).unwrap_or_default();
        if elem != TensorElementType::Float32 {
            return Err(bad(format!("{elem:?} {}", show_shape(&shape))));
        }
        let ok = shape.len() == self.dims.len() + 1 && (shape[0] < 0 || shape[0] == 1) && shape[1..] == *self.dims;
        if ok {
            Ok(())
        } else {
            Err(bad(format!("float32 {}", show_shape(&shape))))
        }
    }
}

/// A shape as ONNX Runtime reports it, unknown sizes as `?`.
pub fn show_shape(shape: &[i64]) -> String {
    let parts: Vec<String> = shape.iter().map(|&d| if d < 0 { "?".to_string() } else { d.to_string() }).collect();
    format!("[{}]", parts.join(", "))
}

/// A loaded model whose inputs and outputs passed the contract.
pub struct Model {
    pub path: PathBuf,
    session: Mutex<Session>,
    /// The contract's inputs that the model has, in the model's order.
    pub inputs: Vec<Expect>,
}

impl Model {
    /// Loads `path` and checks it: every model input must be one of `allowed`, the ones
    /// in `required` must be present, and every output in `outputs` must exist with its
    /// shape. Each refusal names the file, the offending tensor and what was expected.
    /// `missing_hint` is appended to the message for a missing required input.
    pub fn load(path: &Path, threads: usize, allowed: &[Expect], required: &[&str], missing_hint: &str, outputs: &[Expect]) -> Result<Model, String> {
        if !path.is_file() {
            return Err(format!("model file {} does not exist", path.display()));
        }
        let env = crate::runtime::environment()?;
        let oe = |e: ort::Error<ort::session::builder::SessionBuilder>| format!("cannot configure an ONNX Runtime session for {}: {e}", path.display());
        let session = Session::builder(&env)
            .map_err(|e| format!("cannot create an ONNX Runtime session for {}: {e}", path.display()))?
            .with_optimization_level(GraphOptimizationLevel::All)
            .map_err(oe)?
            .with_intra_threads(threads.max(1))
            .map_err(oe)?
            .with_inter_threads(1)
            .map_err(oe)?
            // Threads that spin between runs would steal the control loop's cores.
            .with_intra_op_spinning(false)
            .map_err(oe)?
            .with_inter_op_spinning(false)
            .map_err(oe)?
            .commit_from_file(path)
            .map_err(|e| format!("model {} does not load in ONNX Runtime: {e}", path.display()))?;

        let mut inputs = Vec::new();
        for i in session.inputs() {
            let Some(want) = allowed.iter().find(|a| a.name == i.name()) else {
                let names: Vec<String> = allowed.iter().map(|a| a.describe()).collect();
                return Err(format!(
                    "model {}: unexpected input `{}` ({:?}); the contract allows only {}",
                    path.display(),
                    i.name(),
                    i.dtype(),
                    names.join(" and ")
                ));
            };
            want.check(i, "input", path)?;
            inputs.push(*want);
        }
        for r in required {
            if !inputs.iter().any(|i| i.name == *r) {
                let want = allowed.iter().find(|a| a.name == *r).map(|a| a.describe()).unwrap_or_else(|| format!("`{r}`"));
                let have: Vec<String> = session.inputs().iter().map(|i| format!("`{}`", i.name())).collect();
                return Err(format!(
                    "model {}: missing input {want} (the model's inputs: {}){missing_hint}",
                    path.display(),
                    if have.is_empty() { "none".into() } else { have.join(", ") }
                ));
            }
        }
        for want in outputs {
            let Some(o) = session.outputs().iter().find(|o| o.name() == want.name) else {
                let have: Vec<String> = session.outputs().iter().map(|o| format!("`{}`", o.name())).collect();
                return Err(format!("model {}: missing output {} (the model's outputs: {})", path.display(), want.describe(), have.join(", ")));
            };
            want.check(o, "output", path)?;
        }
        Ok(Model { path: path.to_path_buf(), session: Mutex::new(session), inputs })
    }

    pub fn has_input(&self, name: &str) -> bool {
        self.inputs.iter().any(|i| i.name == name)
    }

    /// Runs the model on batch-1 inputs (`(name, data)`, each shaped `[1, dims...]`) and
    /// returns output `output` as a flat vector. `options` lets another thread terminate
    /// the run.
    pub fn run(&self, feeds: Vec<(&'static str, Vec<f32>)>, output: &str, options: &RunOptions) -> Result<Vec<f32>, String> {
        let mut values = Vec::with_capacity(feeds.len());
        for (name, data) in feeds {
            let want = self.inputs.iter().find(|i| i.name == name).ok_or_else(|| format!("the model has no input `{name}`"))?;
            let mut shape = vec![1usize];
            shape.extend(want.dims.iter().map(|&d| d as usize));
            let t = Tensor::from_array((shape, data)).map_err(|e| format!("input `{name}`: {e}"))?;
            values.push((name, t));
        }
        let mut session = self.session.lock().unwrap_or_else(|p| p.into_inner());
        let outputs = session.run_with_options(values, options).map_err(|e| format!("inference with {} failed: {e}", self.path.display()))?;
        let v = outputs.get(output).ok_or_else(|| format!("the model gave no output `{output}`"))?;
        let (_, data) = v.try_extract_tensor::<f32>().map_err(|e| format!("output `{output}`: {e}"))?;
        Ok(data.to_vec())
    }
}

/// A shared handle to a model, for worker threads.
pub type SharedModel = Arc<Model>;
