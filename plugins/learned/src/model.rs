//! Loading an ONNX model and checking it against a node's contract when the tree loads.
//!
//! The contract is checked on the file's own signature ([`signature`]), without ONNX
//! Runtime. The session is built right after, so that a model the runtime cannot load
//! still stops the tree before its first tick; except where the process only checks
//! trees (`tines validate` sets [`CHECK_ONLY_ENV`]), which then never loads the runtime.

mod signature;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use ort::session::builder::GraphOptimizationLevel;
use ort::session::{RunOptions, Session};
use ort::value::Tensor;

/// Set (to anything but `0`) in a process that only checks trees: models are checked
/// against their contracts from their files, and no ONNX Runtime session is built.
pub const CHECK_ONLY_ENV: &str = "TINES_MODELS_CHECK_ONLY";

/// Whether this process only checks trees (see [`CHECK_ONLY_ENV`]).
pub fn check_only() -> bool {
    std::env::var_os(CHECK_ONLY_ENV).is_some_and(|v| v != "0")
}

/// One axis of a contract's tensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// The batch axis: dynamic (any symbolic or unknown size) or exactly 1.
    N,
    /// Exactly this size.
    Fixed(i64),
    /// Any size, dynamic or fixed; the name is what the contract calls it (`K`, `H`, ...).
    Any(&'static str),
}

impl Dim {
    fn accepts(self, got: i64) -> bool {
        match self {
            Dim::N => got < 0 || got == 1,
            Dim::Fixed(n) => got == n,
            Dim::Any(_) => true,
        }
    }
}

/// One tensor the contract names: its name and its whole shape (all float32).
#[derive(Clone, Copy, Debug)]
pub struct Expect {
    pub name: &'static str,
    pub dims: &'static [Dim],
}

impl Expect {
    pub fn describe(&self) -> String {
        let parts: Vec<String> = self
            .dims
            .iter()
            .map(|d| match d {
                Dim::N => "N".to_string(),
                Dim::Fixed(n) => n.to_string(),
                Dim::Any(s) => s.to_string(),
            })
            .collect();
        let mut notes = Vec::new();
        if self.dims.contains(&Dim::N) {
            notes.push("N dynamic or 1".to_string());
        }
        let any: Vec<&str> = self
            .dims
            .iter()
            .filter_map(|d| if let Dim::Any(s) = d { Some(*s) } else { None })
            .collect();
        if !any.is_empty() {
            notes.push(format!("{} any size", any.join(", ")));
        }
        let tail = if notes.is_empty() {
            String::new()
        } else {
            format!(" ({})", notes.join("; "))
        };
        format!("`{}` float32 [{}]{tail}", self.name, parts.join(", "))
    }

    /// Checks one input or output against this expectation.
    fn check(&self, o: &signature::Tensor, what: &str, file: &Path) -> Result<Vec<i64>, String> {
        let bad = |got: String| {
            format!(
                "model {}: {what} `{}` is {got}, expected {}",
                file.display(),
                self.name,
                self.describe()
            )
        };
        if o.elem_type == 0 {
            return Err(bad("not a tensor".into()));
        }
        let shape = o.shape.clone().unwrap_or_default();
        if o.elem_type != signature::FLOAT {
            return Err(bad(format!(
                "{} {}",
                signature::elem_name(o.elem_type),
                show_shape(&shape)
            )));
        }
        let ok = shape.len() == self.dims.len()
            && self.dims.iter().zip(&shape).all(|(d, &s)| d.accepts(s));
        if ok {
            Ok(shape)
        } else {
            Err(bad(format!("float32 {}", show_shape(&shape))))
        }
    }

    /// The batch-1 shape of this tensor, for contracts whose sizes are all fixed but N.
    pub fn batch1_shape(&self) -> Result<Vec<usize>, String> {
        self.dims
            .iter()
            .map(|d| match d {
                Dim::N => Ok(1),
                Dim::Fixed(n) => Ok(*n as usize),
                Dim::Any(s) => Err(format!("`{}`: axis {s} has no fixed size", self.name)),
            })
            .collect()
    }
}

/// A shape as ONNX Runtime reports it, unknown sizes as `?`.
pub fn show_shape(shape: &[i64]) -> String {
    let parts: Vec<String> = shape
        .iter()
        .map(|&d| {
            if d < 0 {
                "?".to_string()
            } else {
                d.to_string()
            }
        })
        .collect();
    format!("[{}]", parts.join(", "))
}

/// A loaded model whose inputs and outputs passed the contract.
pub struct Model {
    pub path: PathBuf,
    threads: usize,
    /// Built by `load` (or, in a check-only process, on first use); shared with every
    /// other `Model` of the same file contents and threads in this process.
    session: OnceLock<Arc<Mutex<Session>>>,
    /// The file as checked, so that the shared session is the one of these bytes.
    bytes: Arc<[u8]>,
    metadata: Vec<(String, String)>,
    /// The contract's inputs that the model has, in the model's order.
    pub inputs: Vec<Expect>,
    /// The model's declared shapes of those inputs (negative: dynamic).
    pub input_shapes: Vec<Vec<i64>>,
    /// The declared shapes of the contract's outputs, in the contract's order.
    pub output_shapes: Vec<Vec<i64>>,
}

impl Model {
    /// Loads `path` and checks it: every model input must be one of `allowed`, the ones
    /// in `required` must be present, and every output in `outputs` must exist with its
    /// shape. Each refusal names the file, the offending tensor and what was expected.
    /// `missing_hint` is appended to the message for a missing required input.
    pub fn load(
        path: &Path,
        threads: usize,
        allowed: &[Expect],
        required: &[&str],
        missing_hint: &str,
        outputs: &[Expect],
    ) -> Result<Model, String> {
        if !path.is_file() {
            return Err(format!("model file {} does not exist", path.display()));
        }
        let bytes = std::fs::read(path)
            .map_err(|e| format!("cannot read model file {}: {e}", path.display()))?;
        let sig = signature::read(&bytes).map_err(|e| {
            format!(
                "model {} does not load: not a readable ONNX file ({e})",
                path.display()
            )
        })?;
        let mut inputs = Vec::new();
        let mut input_shapes = Vec::new();
        for i in &sig.inputs {
            let Some(want) = allowed.iter().find(|a| a.name == i.name) else {
                let names: Vec<String> = allowed.iter().map(|a| a.describe()).collect();
                return Err(format!(
                    "model {}: unexpected input `{}` ({:?}); the contract allows only {}",
                    path.display(),
                    i.name,
                    signature::elem_name(i.elem_type),
                    names.join(" and ")
                ));
            };
            input_shapes.push(want.check(i, "input", path)?);
            inputs.push(*want);
        }
        for r in required {
            if !inputs.iter().any(|i| i.name == *r) {
                let want = allowed
                    .iter()
                    .find(|a| a.name == *r)
                    .map(|a| a.describe())
                    .unwrap_or_else(|| format!("`{r}`"));
                let have: Vec<String> =
                    sig.inputs.iter().map(|i| format!("`{}`", i.name)).collect();
                return Err(format!(
                    "model {}: missing input {want} (the model's inputs: {}){missing_hint}",
                    path.display(),
                    if have.is_empty() {
                        "none".into()
                    } else {
                        have.join(", ")
                    }
                ));
            }
        }
        let mut output_shapes = Vec::new();
        for want in outputs {
            let Some(o) = sig.outputs.iter().find(|o| o.name == want.name) else {
                let have: Vec<String> = sig
                    .outputs
                    .iter()
                    .map(|o| format!("`{}`", o.name))
                    .collect();
                return Err(format!(
                    "model {}: missing output {} (the model's outputs: {})",
                    path.display(),
                    want.describe(),
                    have.join(", ")
                ));
            };
            output_shapes.push(want.check(o, "output", path)?);
        }
        let model = Model {
            path: path.to_path_buf(),
            threads: threads.max(1),
            session: OnceLock::new(),
            bytes: bytes.into(),
            metadata: sig.metadata,
            inputs,
            input_shapes,
            output_shapes,
        };
        if !check_only() {
            model.session()?;
        }
        Ok(model)
    }

    /// The model's ONNX Runtime session, built on first use.
    fn session(&self) -> Result<&Mutex<Session>, String> {
        if let Some(s) = self.session.get() {
            return Ok(s);
        }
        let built = shared_session(&self.path, self.threads, &self.bytes)?;
        // Two threads may race to get it; either session serves.
        Ok(self.session.get_or_init(|| built))
    }

    /// Whether no session exists (a check-only process that has not run the model):
    /// a node skips its warm-up runs then.
    pub fn unbuilt(&self) -> bool {
        self.session.get().is_none()
    }

    /// A custom metadata entry of the model file (`metadata_props` in ONNX), if present.
    pub fn metadata(&self, key: &str) -> Option<String> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    }

    pub fn has_input(&self, name: &str) -> bool {
        self.inputs.iter().any(|i| i.name == name)
    }

    /// The model's declared shape of input `name` (negative sizes are dynamic).
    pub fn input_shape(&self, name: &str) -> Option<&[i64]> {
        self.inputs
            .iter()
            .position(|i| i.name == name)
            .map(|k| self.input_shapes[k].as_slice())
    }

    /// Runs the model on batch-1 inputs (`(name, data)`, each shaped as its contract with
    /// N = 1) and returns output `output` as a flat vector. `options` lets another thread
    /// terminate the run.
    pub fn run(
        &self,
        feeds: Vec<(&'static str, Vec<f32>)>,
        output: &str,
        options: &RunOptions,
    ) -> Result<Vec<f32>, String> {
        let mut shaped = Vec::with_capacity(feeds.len());
        for (name, data) in feeds {
            let want = self
                .inputs
                .iter()
                .find(|i| i.name == name)
                .ok_or_else(|| format!("the model has no input `{name}`"))?;
            shaped.push((name, want.batch1_shape()?, data));
        }
        let mut out = self.run_shaped(shaped, &[output], options)?;
        Ok(out.pop().map(|(_, d)| d).unwrap_or_default())
    }

    /// Runs the model on inputs of explicit shapes and returns the named outputs, each as
    /// (shape, flat data), in the order asked.
    pub fn run_shaped(
        &self,
        feeds: Vec<(&'static str, Vec<usize>, Vec<f32>)>,
        outputs: &[&str],
        options: &RunOptions,
    ) -> Result<Vec<Output>, String> {
        let mut values = Vec::with_capacity(feeds.len());
        for (name, shape, data) in feeds {
            if !self.has_input(name) {
                return Err(format!("the model has no input `{name}`"));
            }
            let t =
                Tensor::from_array((shape, data)).map_err(|e| format!("input `{name}`: {e}"))?;
            values.push((name, t));
        }
        let mut session = self.session()?.lock().unwrap_or_else(|p| p.into_inner());
        let results = session
            .run_with_options(values, options)
            .map_err(|e| format!("inference with {} failed: {e}", self.path.display()))?;
        let mut out = Vec::with_capacity(outputs.len());
        for name in outputs {
            let v = results
                .get(*name)
                .ok_or_else(|| format!("the model gave no output `{name}`"))?;
            let (shape, data) = v
                .try_extract_tensor::<f32>()
                .map_err(|e| format!("output `{name}`: {e}"))?;
            out.push((
                shape.iter().map(|&d| d.max(0) as usize).collect(),
                data.to_vec(),
            ));
        }
        Ok(out)
    }
}

/// One output of a run: its shape and flat data.
pub type Output = (Vec<usize>, Vec<f32>);

/// A shared handle to a model, for worker threads.
pub type SharedModel = Arc<Model>;

/// Sessions built in this process: (file, threads, the file's bytes) and the session.
type SessionCache = Vec<(PathBuf, usize, Arc<[u8]>, Arc<Mutex<Session>>)>;

/// How many sessions the process keeps (the oldest goes first).
const KEPT_SESSIONS: usize = 16;

/// The session of `path` with `threads`, built once per process for the same bytes: an
/// eval runs every job's tree in one process, and building the session (graph
/// optimisation included) was about 40 ms of each job. A file changed on disk has other
/// bytes and gets a new session. A session carries no state from one run to the next,
/// so sharing it changes no result; runs of one session take turns (its mutex).
fn shared_session(
    path: &Path,
    threads: usize,
    bytes: &Arc<[u8]>,
) -> Result<Arc<Mutex<Session>>, String> {
    static CACHE: Mutex<SessionCache> = Mutex::new(Vec::new());
    let found = |c: &SessionCache| {
        c.iter()
            .find(|(p, t, b, _)| p == path && *t == threads && b[..] == bytes[..])
            .map(|e| e.3.clone())
    };
    if let Some(s) = found(&CACHE.lock().unwrap_or_else(|p| p.into_inner())) {
        return Ok(s);
    }
    // Built outside the lock: another model's load need not wait for this one.
    let built = Arc::new(Mutex::new(build_session(path, threads)?));
    let mut cache = CACHE.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(s) = found(&cache) {
        return Ok(s);
    }
    if cache.len() >= KEPT_SESSIONS {
        cache.remove(0);
    }
    cache.push((path.to_path_buf(), threads, bytes.clone(), built.clone()));
    Ok(built)
}

/// An ONNX Runtime session for `path`, loading the runtime on first use.
fn build_session(path: &Path, threads: usize) -> Result<Session, String> {
    let env = crate::runtime::environment()?;
    let oe = |e: ort::Error<ort::session::builder::SessionBuilder>| {
        format!(
            "cannot configure an ONNX Runtime session for {}: {e}",
            path.display()
        )
    };
    Session::builder(&env)
        .map_err(|e| {
            format!(
                "cannot create an ONNX Runtime session for {}: {e}",
                path.display()
            )
        })?
        .with_optimization_level(GraphOptimizationLevel::All)
        .map_err(oe)?
        .with_intra_threads(threads)
        .map_err(oe)?
        .with_inter_threads(1)
        .map_err(oe)?
        // Threads that spin between runs would steal the control loop's cores.
        .with_intra_op_spinning(false)
        .map_err(oe)?
        .with_inter_op_spinning(false)
        .map_err(oe)?
        .commit_from_file(path)
        .map_err(|e| {
            format!(
                "model {} does not load in ONNX Runtime: {e}",
                path.display()
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two loads of one file share one session (an eval's jobs build it once); other
    /// threads, or other bytes at the same path, get their own.
    #[test]
    fn loads_of_the_same_bytes_share_one_session() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/test");
        let hv = root.join("hapticvis_tiny.onnx");
        let contract = [crate::classify::IMAGE, crate::classify::HAPTIC];
        let load = |p: &Path, threads| {
            let m =
                Model::load(p, threads, &contract, &[], "", &[crate::classify::LOGITS]).unwrap();
            m.session().unwrap();
            m
        };
        let (a, b, c) = (load(&hv, 1), load(&hv, 1), load(&hv, 2));
        let s = |m: &Model| m.session.get().unwrap().clone();
        assert!(Arc::ptr_eq(&s(&a), &s(&b)));
        assert!(!Arc::ptr_eq(&s(&a), &s(&c)));
        let dir = tines_scratch::fresh("session-cache");
        let copy = dir.join("model.onnx");
        std::fs::copy(&hv, &copy).unwrap();
        let d = load(&copy, 1);
        std::fs::copy(root.join("vision_only_tiny.onnx"), &copy).unwrap();
        let e = load(&copy, 1);
        assert!(
            !Arc::ptr_eq(&s(&d), &s(&e)),
            "a changed file got the old session"
        );
        let feeds = || {
            vec![
                ("image", vec![0.5f32; 3 * 200 * 200]),
                ("haptic", vec![1.0f32; 26]),
            ]
        };
        let opts = RunOptions::new().unwrap();
        assert_eq!(
            a.run(feeds(), "logits", &opts).unwrap(),
            c.run(feeds(), "logits", &opts).unwrap()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The signature read from the file is what ONNX Runtime reports, for every model in
    /// the repository (shipped and test models, from every exporter used): the same
    /// inputs and outputs, element types and ranks; sizes equal, except that ONNX
    /// Runtime may infer a size for an output axis the file leaves symbolic.
    #[test]
    fn file_signature_matches_onnx_runtime() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let mut files: Vec<PathBuf> = Vec::new();
        for dir in [root.clone(), root.join("test")] {
            for e in std::fs::read_dir(&dir).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "onnx") {
                    files.push(p);
                }
            }
        }
        assert!(files.len() >= 10, "{files:?}");
        let same = |ours: &[signature::Tensor], theirs: &[ort::value::Outlet], f: &Path| {
            assert_eq!(ours.len(), theirs.len(), "{f:?}");
            for (o, t) in ours.iter().zip(theirs) {
                let ty = t.dtype();
                assert_eq!(o.name, t.name(), "{f:?}");
                assert_eq!(
                    Some(signature::elem_name(o.elem_type)),
                    ty.tensor_type().map(|t| format!("{t:?}")),
                    "{f:?} {}",
                    o.name
                );
                let theirs = ty.tensor_shape().map(|s| s.to_vec()).unwrap_or_default();
                let ours = o.shape.clone().unwrap_or_default();
                let fits = ours.len() == theirs.len()
                    && ours.iter().zip(&theirs).all(|(a, b)| a == b || *a < 0);
                assert!(fits, "{f:?} {}: file {ours:?}, runtime {theirs:?}", o.name);
            }
        };
        for f in files {
            let sig = signature::read(&std::fs::read(&f).unwrap()).unwrap();
            let session = build_session(&f, 1).unwrap();
            same(&sig.inputs, session.inputs(), &f);
            same(&sig.outputs, session.outputs(), &f);
            for (k, v) in &sig.metadata {
                assert_eq!(
                    session.metadata().unwrap().custom(k).as_ref(),
                    Some(v),
                    "{f:?}"
                );
            }
        }
    }
}
