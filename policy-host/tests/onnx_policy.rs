//! The exported ONNX model under tract against the trainer's forward pass, and every way a model
//! file can be wrong.

use std::path::{Path, PathBuf};

use policy_host::features::BELIEF_LAYOUT;
use policy_host::network::{Architecture, QNetwork};
use policy_host::onnx::{self, PolicyMetadata};
use policy_host::policy::{Golden, Policy, PolicyError, golden_path};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn metadata() -> PolicyMetadata {
    PolicyMetadata {
        task: "cube-on-table".into(),
        layout: BELIEF_LAYOUT.into(),
        n_joints: 7,
        n_components: 2,
        n_controllers: 10,
    }
}

fn network(seed: u64) -> QNetwork {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    QNetwork::new(Architecture::paper(54, 10), &mut rng)
}

fn features(seed: u64) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..54).map(|_| rng.random_range(-2.0f32..2.0)).collect()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("proprio-onnx-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("policy.onnx")
}

/// Writes `net` and a golden file computed by our forward pass.
fn write(path: &Path, net: &QNetwork, metadata: &PolicyMetadata) {
    std::fs::write(path, onnx::to_bytes(net, metadata)).unwrap();
    let input = features(99);
    let golden = Golden {
        output: net.q_values_one(&input),
        input,
        tolerance: 1e-4,
    };
    std::fs::write(golden_path(path), toml::to_string(&golden).unwrap()).unwrap();
}

#[test]
fn tract_reproduces_the_trainers_forward_pass() {
    let net = network(1);
    let path = scratch("match");
    write(&path, &net, &metadata());
    let mut policy = Policy::load(&path, &metadata()).expect("loads");
    let mut worst = 0.0f32;
    let mut q = vec![0.0; 10];
    for seed in 0..50 {
        let x = features(seed);
        policy.q_values(&x, &mut q).unwrap();
        let ours = net.q_values_one(&x);
        for (a, b) in q.iter().zip(&ours) {
            worst = worst.max((a - b).abs() / (1.0 + b.abs()));
        }
    }
    println!("tract vs the trainer's forward pass: worst relative difference {worst:.2e}");
    assert!(worst < 1e-5, "worst difference {worst}");
}

#[test]
fn a_corrupt_file_is_refused() {
    let path = scratch("corrupt");
    write(&path, &network(1), &metadata());
    let mut bytes = std::fs::read(&path).unwrap();
    bytes.truncate(bytes.len() / 3);
    std::fs::write(&path, &bytes).unwrap();
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(matches!(error, PolicyError::Corrupt { .. }), "{error}");
    assert!(
        error.to_string().contains("not a valid ONNX model"),
        "{error}"
    );
    std::fs::write(&path, b"not a model at all").unwrap();
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(
        matches!(
            error,
            PolicyError::Corrupt { .. } | PolicyError::Metadata { .. }
        ),
        "{error}"
    );
}

#[test]
fn a_missing_file_names_the_path() {
    let path = scratch("missing").with_file_name("absent.onnx");
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(matches!(error, PolicyError::Io { .. }), "{error}");
    assert!(error.to_string().contains("absent.onnx"), "{error}");
}

#[test]
fn a_model_for_another_task_is_refused() {
    let path = scratch("task");
    let other = PolicyMetadata {
        task: "peg-in-hole".into(),
        ..metadata()
    };
    write(&path, &network(1), &other);
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(matches!(error, PolicyError::WrongTask { .. }), "{error}");
    assert!(error.to_string().contains("peg-in-hole"), "{error}");
}

#[test]
fn a_model_whose_graph_does_not_fit_its_metadata_is_refused() {
    // Metadata says 10 controllers and 54 features; the graph has 8 outputs.
    let path = scratch("shape");
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let net = QNetwork::new(Architecture::paper(54, 8), &mut rng);
    std::fs::write(&path, onnx::to_bytes(&net, &metadata())).unwrap();
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    match &error {
        PolicyError::WrongShape {
            tensor, expected, ..
        } => {
            assert_eq!(*tensor, "output");
            assert_eq!(expected, &vec![1, 10]);
        }
        other => panic!("expected a shape error, got {other}"),
    }
    // And one that takes 40 features.
    let net = QNetwork::new(Architecture::paper(40, 10), &mut rng);
    std::fs::write(&path, onnx::to_bytes(&net, &metadata())).unwrap();
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(
        matches!(
            error,
            PolicyError::WrongShape {
                tensor: "input",
                ..
            }
        ),
        "{error}"
    );
}

#[test]
fn a_model_that_does_not_reproduce_its_golden_output_is_refused() {
    let path = scratch("golden");
    write(&path, &network(1), &metadata());
    // Replace the weights but keep the golden file of the first network.
    std::fs::write(&path, onnx::to_bytes(&network(2), &metadata())).unwrap();
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(
        matches!(error, PolicyError::GoldenMismatch { .. }),
        "{error}"
    );
}

#[test]
fn a_missing_or_malformed_golden_file_is_refused() {
    let path = scratch("golden-file");
    write(&path, &network(1), &metadata());
    std::fs::write(
        golden_path(&path),
        "input = [1.0]\noutput = []\ntolerance = 1e-4\n",
    )
    .unwrap();
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(matches!(error, PolicyError::Golden { .. }), "{error}");
    assert!(error.to_string().contains("input has 1 values"), "{error}");
    std::fs::remove_file(golden_path(&path)).unwrap();
    let error = Policy::load(&path, &metadata()).err().expect("refused");
    assert!(matches!(error, PolicyError::Io { .. }), "{error}");
}

#[test]
fn the_weights_read_back_from_a_model_are_the_ones_exported() {
    let net = network(3);
    let proto = onnx::model(&net, &metadata());
    assert_eq!(
        onnx::read_network(&proto, net.architecture),
        Ok(net.clone())
    );

    let mut missing = proto.clone();
    let graph = missing.graph.as_mut().unwrap();
    graph.initializer.retain(|t| t.name != "block2.second.b");
    let error = onnx::read_network(&missing, net.architecture).unwrap_err();
    assert!(error.contains("block2.second.b"), "{error}");

    let wider = Architecture {
        hidden: 65,
        ..net.architecture
    };
    let error = onnx::read_network(&proto, wider).unwrap_err();
    assert!(error.contains("expected f32 [65"), "{error}");
}
