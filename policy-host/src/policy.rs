//! A trained policy as deployed: an ONNX model run by tract, checked at load against the task
//! it is to drive and against the golden input/output pair shipped beside it.
//!
//! A policy is two files: `NAME.onnx` (see [`crate::onnx`]) and `NAME.golden.toml`, which holds
//! one feature vector, the Q-values the trainer's own forward pass gave for it, and the
//! tolerance. At load:
//! 1. the file must parse as ONNX and carry the `proprio.*` metadata;
//! 2. the metadata must match the task: its name, the feature layout, the joints, the mixture
//!    components and the number of controllers;
//! 3. the graph's input must be [1, features] and its output [1, controllers];
//! 4. run on the golden input, tract must reproduce the golden output within the tolerance.
//!
//! Each failure is its own [`PolicyError`], naming the file and what was expected.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tract_onnx::prelude::*;

use crate::network::{Architecture, QNetwork};
use crate::onnx::{METADATA_KEYS, PolicyMetadata};

/// Why a policy cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The file is not a valid ONNX model.
    #[error("{path}: not a valid ONNX model: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What tract said.
        reason: String,
    },
    /// A `proprio.*` metadata entry is missing or unreadable.
    #[error(
        "{path}: metadata `proprio.{key}` is missing or invalid (was this model exported by proprio?)"
    )]
    Metadata {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
    },
    /// The model was trained for another task or layout.
    #[error("{path}: the model is for {found}, expected {expected}")]
    WrongTask {
        /// The file.
        path: PathBuf,
        /// What the model says.
        found: String,
        /// What the task needs.
        expected: String,
    },
    /// The graph's input or output has another shape than the metadata and the task need.
    #[error("{path}: the model's {tensor} has shape {found:?}, expected {expected:?}")]
    WrongShape {
        /// The file.
        path: PathBuf,
        /// `input` or `output`.
        tensor: &'static str,
        /// Its shape (None if not concrete).
        found: Option<Vec<usize>>,
        /// The shape required.
        expected: Vec<usize>,
    },
    /// The golden file is unreadable or inconsistent.
    #[error("{path}: {reason}")]
    Golden {
        /// The golden file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// tract's output on the golden input differs from the golden output.
    #[error(
        "{path}: on the golden input, Q-value {index} is {found}, the golden file says {expected} (tolerance {tolerance})"
    )]
    GoldenMismatch {
        /// The model file.
        path: PathBuf,
        /// The first differing output.
        index: usize,
        /// tract's value.
        found: f32,
        /// The golden value.
        expected: f32,
        /// The allowed difference.
        tolerance: f32,
    },
    /// An inference failed or gave non-finite values.
    #[error("inference failed: {0}")]
    Inference(String),
    /// The task's robot or controllers could not be built to check the model against.
    #[error("the task cannot be set up: {0}")]
    Task(String),
    /// A chooser was given features in a layout it cannot read.
    #[error("the chooser cannot read its input: {0}")]
    Input(String),
}

/// The golden input/output pair of a model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Golden {
    /// A feature vector.
    pub input: Vec<f32>,
    /// The trainer's Q-values for it.
    pub output: Vec<f32>,
    /// Allowed absolute difference per Q-value.
    pub tolerance: f32,
}

/// The golden file beside a model file: `NAME.onnx` → `NAME.golden.toml`.
pub fn golden_path(model: &Path) -> PathBuf {
    model.with_extension("golden.toml")
}

/// A loaded, checked policy.
pub struct Policy {
    metadata: PolicyMetadata,
    state: TypedSimpleState,
    input: Tensor,
}

impl Policy {
    /// Loads `path` and its golden file and checks both against `expected`.
    pub fn load(path: &Path, expected: &PolicyMetadata) -> Result<Self, PolicyError> {
        let bad = |e: &dyn std::fmt::Display| corrupt(path, e);
        let proto = read_proto(path)?;
        let metadata = read_metadata(path, &proto)?;
        check_task(path, &metadata, expected)?;
        let model = tract_onnx::onnx()
            .model_for_proto_model(&proto)
            .and_then(|m| m.into_typed())
            .map_err(|e| bad(&e))?;
        check_shapes(path, &model, &metadata)?;
        let plan = model
            .into_optimized()
            .and_then(|m| m.into_runnable())
            .map_err(|e| bad(&e))?;
        let state = plan.spawn().map_err(|e| bad(&e))?;
        let inputs = input_len(&metadata);
        let mut policy = Self {
            metadata,
            state,
            input: Tensor::zero::<f32>(&[1, inputs]).map_err(|e| bad(&e))?,
        };
        policy.check_golden(path)?;
        Ok(policy)
    }

    /// The model's metadata.
    pub fn metadata(&self) -> &PolicyMetadata {
        &self.metadata
    }

    /// The Q-values of one feature vector, into `q` (one per controller).
    pub fn q_values(&mut self, features: &[f32], q: &mut [f32]) -> Result<(), PolicyError> {
        let inputs = input_len(&self.metadata);
        if features.len() != inputs || q.len() != self.metadata.n_controllers {
            return Err(PolicyError::Inference(format!(
                "{} features and {} Q-values given, the model takes {inputs} and gives {}",
                features.len(),
                q.len(),
                self.metadata.n_controllers
            )));
        }
        let mut input = self
            .input
            .to_plain_array_view_mut::<f32>()
            .map_err(|e| PolicyError::Inference(e.to_string()))?;
        for (slot, value) in input.iter_mut().zip(features) {
            *slot = *value;
        }
        let outputs = self
            .state
            .run(tvec![self.input.clone().into()])
            .map_err(|e| PolicyError::Inference(format!("{e:#}")))?;
        let view = outputs[0]
            .to_plain_array_view::<f32>()
            .map_err(|e| PolicyError::Inference(e.to_string()))?;
        for (slot, value) in q.iter_mut().zip(view.iter()) {
            *slot = *value;
        }
        match q.iter().all(|v| v.is_finite()) {
            true => Ok(()),
            false => Err(PolicyError::Inference("non-finite Q-value".into())),
        }
    }

    fn check_golden(&mut self, path: &Path) -> Result<(), PolicyError> {
        let golden_file = golden_path(path);
        let golden = read_golden(&golden_file)?;
        let bad = |reason: String| PolicyError::Golden {
            path: golden_file.clone(),
            reason,
        };
        if golden.input.len() != input_len(&self.metadata) {
            return Err(bad(format!(
                "input has {} values, the model takes {}",
                golden.input.len(),
                input_len(&self.metadata)
            )));
        }
        if golden.output.len() != self.metadata.n_controllers {
            return Err(bad(format!(
                "output has {} values, the model gives {}",
                golden.output.len(),
                self.metadata.n_controllers
            )));
        }
        if !(golden.tolerance.is_finite() && golden.tolerance > 0.0) {
            return Err(bad(format!("tolerance {} is not > 0", golden.tolerance)));
        }
        let mut q = vec![0.0; golden.output.len()];
        self.q_values(&golden.input, &mut q)?;
        compare_golden(path, &q, &golden)
    }
}

/// The trainer's own network of the policy file `path`, for training onward from it: the file
/// is checked as [`Policy::load`] checks it, its weights are read back, and the trainer's
/// forward pass must reproduce the golden output as tract does.
pub fn load_network(path: &Path, expected: &PolicyMetadata) -> Result<QNetwork, PolicyError> {
    let policy = Policy::load(path, expected)?;
    let metadata = policy.metadata();
    let architecture = Architecture::paper(input_len(metadata), metadata.n_controllers);
    let network = crate::onnx::read_network(&read_proto(path)?, architecture)
        .map_err(|reason| corrupt(path, &reason))?;
    let golden = read_golden(&golden_path(path))?;
    compare_golden(path, &network.q_values_one(&golden.input), &golden)?;
    Ok(network)
}

/// The ONNX protobuf of the file `path`.
fn read_proto(path: &Path) -> Result<tract_onnx::pb::ModelProto, PolicyError> {
    let bytes = std::fs::read(path).map_err(|source| PolicyError::Io {
        path: path.into(),
        source,
    })?;
    tract_onnx::onnx()
        .proto_model_for_read(&mut bytes.as_slice())
        .map_err(|e| corrupt(path, &e))
}

fn corrupt(path: &Path, e: &dyn std::fmt::Display) -> PolicyError {
    PolicyError::Corrupt {
        path: path.into(),
        reason: format!("{e:#}"),
    }
}

/// Whether the Q-values `q` of the model `path` on the golden input are the golden output.
fn compare_golden(path: &Path, q: &[f32], golden: &Golden) -> Result<(), PolicyError> {
    for (index, (found, expected)) in q.iter().zip(&golden.output).enumerate() {
        if (found - expected).abs() > golden.tolerance || !found.is_finite() {
            return Err(PolicyError::GoldenMismatch {
                path: path.into(),
                index,
                found: *found,
                expected: *expected,
                tolerance: golden.tolerance,
            });
        }
    }
    Ok(())
}

/// Input features a model of `metadata` takes.
fn input_len(metadata: &PolicyMetadata) -> usize {
    let n = metadata.n_joints;
    match metadata.layout.as_str() {
        crate::features::POINT_LAYOUT => n + 6,
        _ => metadata.n_components * (2 * n + 13),
    }
}

/// Reads a golden file.
pub fn read_golden(path: &Path) -> Result<Golden, PolicyError> {
    let text = std::fs::read_to_string(path).map_err(|source| PolicyError::Io {
        path: path.into(),
        source,
    })?;
    toml::from_str(&text).map_err(|e| PolicyError::Golden {
        path: path.into(),
        reason: e.to_string(),
    })
}

fn read_metadata(
    path: &Path,
    proto: &tract_onnx::pb::ModelProto,
) -> Result<PolicyMetadata, PolicyError> {
    let value = |key: &'static str| {
        proto
            .metadata_props
            .iter()
            .find(|e| e.key == format!("proprio.{key}"))
            .map(|e| e.value.clone())
            .ok_or(PolicyError::Metadata {
                path: path.into(),
                key,
            })
    };
    let number = |key: &'static str| {
        value(key)?
            .parse::<usize>()
            .map_err(|_| PolicyError::Metadata {
                path: path.into(),
                key,
            })
    };
    let [task, layout, joints, components, controllers] = METADATA_KEYS;
    Ok(PolicyMetadata {
        task: value(task)?,
        layout: value(layout)?,
        n_joints: number(joints)?,
        n_components: number(components)?,
        n_controllers: number(controllers)?,
    })
}

fn check_task(
    path: &Path,
    found: &PolicyMetadata,
    expected: &PolicyMetadata,
) -> Result<(), PolicyError> {
    if found == expected {
        return Ok(());
    }
    let describe = |m: &PolicyMetadata| {
        format!(
            "task `{}` with layout {} ({} joints, {} components, {} controllers)",
            m.task, m.layout, m.n_joints, m.n_components, m.n_controllers
        )
    };
    Err(PolicyError::WrongTask {
        path: path.into(),
        found: describe(found),
        expected: describe(expected),
    })
}

fn check_shapes(
    path: &Path,
    model: &TypedModel,
    metadata: &PolicyMetadata,
) -> Result<(), PolicyError> {
    let checks = [
        ("input", model.input_fact(0), input_len(metadata)),
        ("output", model.output_fact(0), metadata.n_controllers),
    ];
    for (tensor, fact, width) in checks {
        let fact = fact.ok().filter(|f| f.datum_type == f32::datum_type());
        let found = fact.and_then(|f| f.shape.as_concrete().map(|s| s.to_vec()));
        let expected = vec![1, width];
        if found.as_ref() != Some(&expected) {
            return Err(PolicyError::WrongShape {
                path: path.into(),
                tensor,
                found,
                expected,
            });
        }
    }
    Ok(())
}
