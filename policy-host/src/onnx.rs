//! Export of a [`QNetwork`] as an ONNX model (opset 13), written with the ONNX protobuf types
//! that tract exposes, so that the file tract loads is the file we wrote.
//!
//! The graph takes `features` [1, inputs] (f32) and gives `q_values` [1, actions]: Gemm (with
//! transB, so weights keep our outputs × inputs layout), Elu, Add for the residuals, and the
//! dueling head as V + (A − ReduceMean(A)). The model's metadata names the task and the feature
//! layout it was trained for; [`crate::policy`] checks them at load.

use tract_onnx::pb;
use tract_onnx::pb::tensor_proto::DataType;

use nalgebra::{DMatrix, DVector};

use crate::network::{Architecture, Block, Dense, QNetwork};

/// ONNX IR version written (that of opset 13's release).
const IR_VERSION: i64 = 7;
/// The default-domain opset written.
const OPSET: i64 = 13;

/// Name of the input tensor.
pub const INPUT: &str = "features";
/// Name of the output tensor.
pub const OUTPUT: &str = "q_values";

/// What the model's metadata says of the policy.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PolicyMetadata {
    /// The task's name, as in its task file.
    pub task: String,
    /// The feature layout's name and version: `belief-v1` or `point-v1`
    /// (see [`crate::features`]).
    pub layout: String,
    /// Robot joints.
    pub n_joints: usize,
    /// Mixture components of the belief (1 for the point layout).
    pub n_components: usize,
    /// Controllers, one Q-value each.
    pub n_controllers: usize,
}

/// Metadata keys, each prefixed with `proprio.`.
pub const METADATA_KEYS: [&str; 5] = [
    "task",
    "layout",
    "n_joints",
    "n_components",
    "n_controllers",
];

impl PolicyMetadata {
    fn entries(&self) -> Vec<pb::StringStringEntryProto> {
        let values = [
            self.task.clone(),
            self.layout.clone(),
            self.n_joints.to_string(),
            self.n_components.to_string(),
            self.n_controllers.to_string(),
        ];
        METADATA_KEYS
            .iter()
            .zip(values)
            .map(|(key, value)| pb::StringStringEntryProto {
                key: format!("proprio.{key}"),
                value,
            })
            .collect()
    }
}

/// The ONNX model of `net`.
pub fn model(net: &QNetwork, metadata: &PolicyMetadata) -> pb::ModelProto {
    let mut graph = Graph::default();
    let mut h = graph.dense("input", &net.input, INPUT);
    h = graph.elu("input", &h);
    for (k, block) in net.blocks.iter().enumerate() {
        let name = format!("block{k}");
        let inner = graph.dense(&format!("{name}.first"), &block.first, &h);
        let inner = graph.elu(&format!("{name}.first"), &inner);
        let outer = graph.dense(&format!("{name}.second"), &block.second, &inner);
        let sum = graph.node("Add", &format!("{name}.sum"), &[&h, &outer], vec![]);
        h = graph.elu(&format!("{name}.out"), &sum);
    }
    let value = graph.dense("value", &net.value, &h);
    let advantage = graph.dense("advantage", &net.advantage, &h);
    let axes = attribute_ints("axes", &[1]);
    let mean = graph.node("ReduceMean", "advantage.mean", &[&advantage], vec![axes]);
    let centred = graph.node("Sub", "advantage.centred", &[&advantage, &mean], vec![]);
    graph.output_node("Add", "q", &[&value, &centred], OUTPUT);
    let architecture = net.architecture;
    pb::ModelProto {
        ir_version: IR_VERSION,
        opset_import: vec![pb::OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        producer_name: "proprio".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        doc_string: "Dueling double DQN of Wirnshofer et al. (RSS 2020)".into(),
        graph: Some(pb::GraphProto {
            node: graph.nodes,
            name: "q_network".into(),
            initializer: graph.initializers,
            input: vec![value_info(INPUT, architecture.inputs)],
            output: vec![value_info(OUTPUT, architecture.actions)],
            ..Default::default()
        }),
        metadata_props: metadata.entries(),
        ..Default::default()
    }
}

/// The ONNX file of `net`, as bytes.
pub fn to_bytes(net: &QNetwork, metadata: &PolicyMetadata) -> Vec<u8> {
    prost::Message::encode_to_vec(&model(net, metadata))
}

#[derive(Default)]
struct Graph {
    nodes: Vec<pb::NodeProto>,
    initializers: Vec<pb::TensorProto>,
}

impl Graph {
    /// Gemm(x, W, b) with transB = 1: y = x Wᵀ + b.
    fn dense(&mut self, name: &str, layer: &Dense, x: &str) -> String {
        let (outputs, inputs) = layer.w.shape();
        // Row-major outputs × inputs: our column-major matrix, transposed.
        let w: Vec<f32> = layer.w.transpose().as_slice().to_vec();
        self.initializers
            .push(tensor(&format!("{name}.w"), &[outputs, inputs], w));
        self.initializers.push(tensor(
            &format!("{name}.b"),
            &[outputs],
            layer.b.as_slice().to_vec(),
        ));
        let (w_name, b_name) = (format!("{name}.w"), format!("{name}.b"));
        let trans_b = attribute_int("transB", 1);
        self.node(
            "Gemm",
            &format!("{name}.gemm"),
            &[x, &w_name, &b_name],
            vec![trans_b],
        )
    }

    fn elu(&mut self, name: &str, x: &str) -> String {
        let alpha = pb::AttributeProto {
            name: "alpha".into(),
            r#type: pb::attribute_proto::AttributeType::Float as i32,
            f: 1.0,
            ..Default::default()
        };
        self.node("Elu", &format!("{name}.elu"), &[x], vec![alpha])
    }

    /// A node whose single output is named after it; returns that name.
    fn node(
        &mut self,
        op: &str,
        name: &str,
        inputs: &[&str],
        attributes: Vec<pb::AttributeProto>,
    ) -> String {
        self.output_node(op, name, inputs, name);
        self.nodes.last_mut().expect("just pushed").attribute = attributes;
        name.to_string()
    }

    fn output_node(&mut self, op: &str, name: &str, inputs: &[&str], output: &str) {
        self.nodes.push(pb::NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.to_string()],
            name: name.into(),
            op_type: op.into(),
            ..Default::default()
        });
    }
}

fn tensor(name: &str, dims: &[usize], values: Vec<f32>) -> pb::TensorProto {
    pb::TensorProto {
        dims: dims.iter().map(|d| *d as i64).collect(),
        data_type: DataType::Float as i32,
        float_data: values,
        name: name.into(),
        ..Default::default()
    }
}

fn attribute_int(name: &str, value: i64) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Int as i32,
        i: value,
        ..Default::default()
    }
}

fn attribute_ints(name: &str, values: &[i64]) -> pb::AttributeProto {
    pb::AttributeProto {
        name: name.into(),
        r#type: pb::attribute_proto::AttributeType::Ints as i32,
        ints: values.to_vec(),
        ..Default::default()
    }
}

/// A [1, width] f32 tensor's type.
fn value_info(name: &str, width: usize) -> pb::ValueInfoProto {
    use pb::tensor_shape_proto::{Dimension, dimension::Value};
    let dim = |v: usize| Dimension {
        value: Some(Value::DimValue(v as i64)),
        ..Default::default()
    };
    pb::ValueInfoProto {
        name: name.into(),
        r#type: Some(pb::TypeProto {
            value: Some(pb::type_proto::Value::TensorType(pb::type_proto::Tensor {
                elem_type: DataType::Float as i32,
                shape: Some(pb::TensorShapeProto {
                    dim: vec![dim(1), dim(width)],
                }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// The network whose weights `model` holds, read back from the initializers [`model`] writes,
/// for `architecture`: the inverse of the export, so that training can continue from a
/// shipped policy. Fails, naming the tensor, if one is missing or has another shape.
pub fn read_network(
    model: &pb::ModelProto,
    architecture: Architecture,
) -> Result<QNetwork, String> {
    let graph = model.graph.as_ref().ok_or("the model has no graph")?;
    let dense = |name: &str, outputs: usize, inputs: usize| -> Result<Dense, String> {
        let w = initializer(graph, &format!("{name}.w"), &[outputs, inputs])?;
        let b = initializer(graph, &format!("{name}.b"), &[outputs])?;
        Ok(Dense {
            w: DMatrix::from_row_slice(outputs, inputs, w),
            b: DVector::from_column_slice(b),
        })
    };
    let h = architecture.hidden;
    let blocks = (0..architecture.blocks)
        .map(|k| {
            Ok(Block {
                first: dense(&format!("block{k}.first"), h, h)?,
                second: dense(&format!("block{k}.second"), h, h)?,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(QNetwork {
        architecture,
        input: dense("input", h, architecture.inputs)?,
        blocks,
        value: dense("value", 1, h)?,
        advantage: dense("advantage", architecture.actions, h)?,
    })
}

/// The values of the f32 initializer `name`, which must have the shape `dims`.
fn initializer<'a>(
    graph: &'a pb::GraphProto,
    name: &str,
    dims: &[usize],
) -> Result<&'a [f32], String> {
    let tensor = graph
        .initializer
        .iter()
        .find(|t| t.name == name)
        .ok_or_else(|| format!("no initializer `{name}`"))?;
    let expected: Vec<i64> = dims.iter().map(|d| *d as i64).collect();
    let count: usize = dims.iter().product();
    let is_float = tensor.data_type == DataType::Float as i32;
    if !is_float || tensor.dims != expected || tensor.float_data.len() != count {
        return Err(format!(
            "initializer `{name}` is {:?} with {} f32 values, expected f32 {dims:?} \
             (only models exported by proprio can be read back)",
            tensor.dims,
            tensor.float_data.len()
        ));
    }
    Ok(&tensor.float_data)
}
