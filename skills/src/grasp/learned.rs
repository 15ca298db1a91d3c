//! The learned force-closure classifier: a small network over each grasp's scalars — among
//! them the analytic test's contacts read off the cloud ([`super::touch`]) — and, for a model
//! that takes them, its grasp images ([`super::image`]); trained on the analytic test's labels
//! (`scripts/train-grasp-classifier`), run by ONNX Runtime through `ort` — one batched call
//! per plan. The images are built only when the model has an `images` input.
//!
//! ONNX Runtime is loaded at run time (`load-dynamic`): from `ORT_DYLIB_PATH`, which
//! `scripts/setup` fetches and `scripts/run` / `scripts/test` export. The model ships inside
//! the crate ([`GraspNet::shipped`]); another can be loaded from a file.

use super::detect::Hypothesis;
use super::gripper::GripperModel;
use super::image::{Batch, CHANNELS, EXTRAS, IMAGE_LEN, ImageSource, SIDE};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// The shipped model (`skills/models/grasp_closure.onnx`).
pub const SHIPPED_MODEL: &[u8] = include_bytes!("../../models/grasp_closure.onnx");
/// The decision threshold when a model does not carry one (training stores the one it chose
/// in the model's metadata, key `threshold`).
pub const DEFAULT_THRESHOLD: f32 = 0.5;

/// Why the learned classifier cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearnedError {
    /// ONNX Runtime's library is missing or unusable.
    #[error(
        "ONNX Runtime is not available ({0}); the learned grasp classifier needs its library: run \
         scripts/setup (it fetches onnxruntime 1.31.1 from PyPI into .cairn/onnxruntime) and set \
         ORT_DYLIB_PATH to .cairn/onnxruntime/libonnxruntime.so.1.31.1 (scripts/run and scripts/test \
         do), or use the analytic classifier"
    )]
    Runtime(String),
    /// The model cannot be read or is not one this code can feed.
    #[error("grasp classifier model {path}: {message}")]
    Model {
        /// Where it came from.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// Inference failed.
    #[error("grasp classifier inference: {0}")]
    Inference(String),
}

/// ONNX Runtime, loaded once per process, and its one environment.
fn runtime() -> Result<&'static ort::environment::Environment, LearnedError> {
    static LOADED: OnceLock<Result<ort::environment::Environment, String>> = OnceLock::new();
    LOADED
        .get_or_init(|| {
            let path: PathBuf = match std::env::var_os("ORT_DYLIB_PATH") {
                Some(p) if !p.is_empty() => p.into(),
                _ => return Err("ORT_DYLIB_PATH is not set".into()),
            };
            if !path.is_file() {
                return Err(format!("ORT_DYLIB_PATH={} is not a file", path.display()));
            }
            let builder = ort::init_from(&path).map_err(|e| e.to_string())?;
            builder.with_name("cairn").build().map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|e| LearnedError::Runtime(e.clone()))
}

/// A loaded classifier.
pub struct GraspNet {
    session: Mutex<ort::session::Session>,
    /// The images of the last call, their memory kept for the next ([`GraspNet::classify`]).
    scratch: Mutex<Batch>,
    /// Probability at or above which a grasp counts as force-closed.
    pub threshold: f32,
    /// Whether the model takes grasp images (input `images`) beside the scalars.
    images: bool,
    source: String,
}

impl std::fmt::Debug for GraspNet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GraspNet")
            .field("source", &self.source)
            .field("threshold", &self.threshold)
            .field("images", &self.images)
            .finish()
    }
}

impl GraspNet {
    /// The model shipped with Cairn.
    pub fn shipped() -> Result<Self, LearnedError> {
        Self::from_bytes(SHIPPED_MODEL, "shipped")
    }

    /// A model from an ONNX file: inputs `images` [n, 20, 16, 16] and `extras` [n, 18], or
    /// `extras` alone; output `probability` \[n\].
    pub fn from_file(path: &Path) -> Result<Self, LearnedError> {
        let bytes = std::fs::read(path)
            .map_err(|e| LearnedError::Model { path: path.display().to_string(), message: e.to_string() })?;
        Self::from_bytes(&bytes, &path.display().to_string())
    }

    fn from_bytes(bytes: &[u8], source: &str) -> Result<Self, LearnedError> {
        let env = runtime()?;
        let bad = |e: ort::Error| LearnedError::Model { path: source.into(), message: e.to_string() };
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let session = ort::session::Session::builder(env)
            .map_err(bad)?
            .with_intra_threads(threads)
            .map_err(|e| bad(e.into()))?
            .commit_from_memory(bytes)
            .map_err(bad)?;
        let names: Vec<&str> = session.inputs().iter().map(|i| i.name()).collect();
        let images = match names[..] {
            ["images", "extras"] => true,
            ["extras"] => false,
            _ => {
                return Err(LearnedError::Model {
                    path: source.into(),
                    message: format!("expected inputs [images, extras] or [extras], found {names:?}"),
                });
            }
        };
        if session.outputs().len() != 1 {
            return Err(LearnedError::Model {
                path: source.into(),
                message: format!("expected one output, found {}", session.outputs().len()),
            });
        }
        // The layout this code writes: [n, CHANNELS, SIDE, SIDE] (images) and [n, EXTRAS].
        let dims: Vec<Vec<i64>> = session
            .inputs()
            .iter()
            .map(|i| i.dtype().tensor_shape().map(|s| s.iter().skip(1).copied().collect()).unwrap_or_default())
            .collect();
        let mut want = vec![vec![EXTRAS as i64]];
        if images {
            want.insert(0, vec![CHANNELS as i64, SIDE as i64, SIDE as i64]);
        }
        if dims != want {
            return Err(LearnedError::Model {
                path: source.into(),
                message: format!(
                    "its inputs are {:?} after the batch axis; this code writes {want:?} ({}; retrain with scripts/train-grasp-classifier)",
                    dims,
                    names.join(", ")
                ),
            });
        }
        let threshold = session
            .metadata()
            .ok()
            .and_then(|m| m.custom("threshold"))
            .and_then(|t| t.parse::<f32>().ok())
            .filter(|t| (0.0..=1.0).contains(t))
            .unwrap_or(DEFAULT_THRESHOLD);
        Ok(GraspNet {
            session: Mutex::new(session),
            scratch: Mutex::default(),
            threshold,
            images,
            source: source.into(),
        })
    }

    /// Whether the model takes grasp images beside the scalars.
    pub fn takes_images(&self) -> bool {
        self.images
    }

    /// The probability that each of `hypotheses` (each with its gripper model from `model`)
    /// is force-closed: their scalars (and images, if the model takes them) from `src`,
    /// written into memory the net keeps from call to call (while another call holds it, into
    /// fresh memory), then one call for the batch.
    pub fn classify<'m>(
        &self,
        src: &ImageSource,
        hypotheses: &[Hypothesis],
        model: impl Fn(&Hypothesis) -> Option<&'m GripperModel> + Sync,
    ) -> Result<Vec<f32>, LearnedError> {
        let mut fresh = Batch::default();
        let mut kept = self.scratch.try_lock().ok();
        let b = kept.as_deref_mut().unwrap_or(&mut fresh);
        src.fill(b, hypotheses, model, self.images);
        self.probabilities(b)
    }

    /// The probability that each grasp of `batch` is force-closed: one call for the batch
    /// (whose images, for a model that takes none, are not read).
    pub fn probabilities(&self, batch: &Batch) -> Result<Vec<f32>, LearnedError> {
        if batch.n == 0 {
            return Ok(Vec::new());
        }
        if (self.images && batch.images.len() != batch.n * IMAGE_LEN) || batch.extras.len() != batch.n * EXTRAS {
            return Err(LearnedError::Inference("batch arrays do not match its count".into()));
        }
        let err = |e: ort::Error| LearnedError::Inference(e.to_string());
        let extras = ort::value::TensorRef::from_array_view(([batch.n, EXTRAS], &batch.extras[..])).map_err(err)?;
        let mut session = self.session.lock().unwrap_or_else(|p| p.into_inner());
        let out = if self.images {
            let images = ort::value::TensorRef::from_array_view(([batch.n, CHANNELS, SIDE, SIDE], &batch.images[..]))
                .map_err(err)?;
            session.run(ort::inputs!["images" => images, "extras" => extras])
        } else {
            session.run(ort::inputs!["extras" => extras])
        }
        .map_err(err)?;
        let (_, p) = out[0].try_extract_tensor::<f32>().map_err(err)?;
        if p.len() != batch.n {
            return Err(LearnedError::Inference(format!("{} outputs for {} grasps", p.len(), batch.n)));
        }
        Ok(p.to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped model; ONNX Runtime must be there (`scripts/test` sets it up).
    fn shipped() -> GraspNet {
        GraspNet::shipped().unwrap_or_else(|e| panic!("{e} (run the tests through scripts/test)"))
    }

    #[test]
    fn the_shipped_model_scores_a_batch_in_one_call() {
        let net = shipped();
        assert!(net.threshold > 0.0 && net.threshold < 1.0);
        let b = Batch { n: 3, images: vec![0.0; 3 * IMAGE_LEN], extras: vec![0.0; 3 * EXTRAS] };
        let p = net.probabilities(&b).unwrap();
        assert_eq!(p.len(), 3);
        assert!(p.iter().all(|v| (0.0..=1.0).contains(v)));
        assert_eq!(p[0], p[2]);
        let wrong = Batch { n: 2, images: vec![0.0; 2 * IMAGE_LEN], extras: vec![0.0; EXTRAS] };
        assert!(matches!(net.probabilities(&wrong), Err(LearnedError::Inference(_))));
        assert_eq!(net.probabilities(&Batch::default()).unwrap(), Vec::<f32>::new());
    }

    /// The CNN shipped beside the default model, over grasp images and the scalars.
    fn cnn() -> GraspNet {
        GraspNet::from_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("models/grasp_closure_cnn.onnx"))
            .unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_images_are_fed_only_to_a_model_that_takes_them() {
        let (net, cnn) = (shipped(), cnn());
        assert!(!net.takes_images() && cnn.takes_images());
        // The scalars alone are all the shipped model reads; the CNN needs its images.
        let scalars = Batch { n: 2, images: Vec::new(), extras: vec![0.0; 2 * EXTRAS] };
        assert_eq!(net.probabilities(&scalars).unwrap().len(), 2);
        assert!(matches!(cnn.probabilities(&scalars), Err(LearnedError::Inference(_))));
        let full = Batch { images: vec![0.0; 2 * IMAGE_LEN], ..scalars.clone() };
        assert_eq!(cnn.probabilities(&full).unwrap().len(), 2);
        assert_eq!(net.probabilities(&full).unwrap(), net.probabilities(&scalars).unwrap());
    }

    #[test]
    fn a_file_that_is_not_a_model_is_a_model_error() {
        let _ = shipped();
        let f = std::env::temp_dir().join(format!("cairn-not-a-model-{}.onnx", std::process::id()));
        std::fs::write(&f, b"not onnx").unwrap();
        let e = GraspNet::from_file(&f).unwrap_err();
        std::fs::remove_file(&f).ok();
        assert!(matches!(e, LearnedError::Model { .. }), "{e}");
    }
}
