//! The Const tensors of a frozen TensorFlow `GraphDef` (the seed's IL network,
//! `initial_weights/simple_model/model.pb`, TF 1.4: `Actor/Weights/{h1,h2,h3,out}` and
//! `Actor/Biases/{b1,b2,b3,out}`), read straight from the protobuf wire format.
//!
//! Only what a float Const needs is decoded (field numbers from TensorFlow's
//! `core/framework/{graph,node_def,attr_value,tensor,tensor_shape}.proto`):
//! `GraphDef.node` = 1; `NodeDef.name` = 1, `.op` = 2, `.attr` = 5 (map entries: key 1,
//! value 2); `AttrValue.tensor` = 8; `TensorProto.dtype` = 1 (DT_FLOAT = 1),
//! `.tensor_shape` = 2, `.tensor_content` = 4 (raw little-endian), `.float_val` = 5;
//! `TensorShapeProto.dim` = 2; `Dim.size` = 1. Every other field is skipped by its wire type,
//! as protobuf requires.

use super::numpy::Array;
use std::collections::BTreeMap;

/// Why a GraphDef could not be read.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum GraphError {
    /// The protobuf encoding is broken at this byte offset (of the innermost message).
    Wire {
        /// Offset.
        offset: usize,
        /// What was wrong.
        message: &'static str,
    },
    /// A Const tensor is not float32, or its data does not fill its shape.
    Tensor {
        /// Node name.
        node: String,
        /// What was wrong.
        message: String,
    },
}

impl std::fmt::Display for GraphError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GraphError::Wire { offset, message } => {
                write!(f, "not a valid GraphDef: byte {offset}: {message}")
            }
            GraphError::Tensor { node, message } => write!(f, "Const `{node}`: {message}"),
        }
    }
}

impl std::error::Error for GraphError {}

/// One field of a protobuf message: its number and payload.
enum Field<'a> {
    Varint(u64),
    Bytes(&'a [u8]),
    /// 32- or 64-bit fixed values, which no field read here uses.
    Fixed,
}

/// Iterates the fields of one message.
struct Fields<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Fields<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Fields { bytes, at: 0 }
    }

    fn error(&self, message: &'static str) -> GraphError {
        GraphError::Wire { offset: self.at, message }
    }

    fn varint(&mut self) -> Result<u64, GraphError> {
        let mut value = 0u64;
        for shift in (0..64).step_by(7) {
            let &byte = self.bytes.get(self.at).ok_or_else(|| self.error("truncated varint"))?;
            self.at += 1;
            value |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(self.error("varint longer than 10 bytes"))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], GraphError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| self.error("truncated field"))?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }

    fn next(&mut self) -> Option<Result<(u64, Field<'a>), GraphError>> {
        (self.at < self.bytes.len()).then(|| {
            let key = self.varint()?;
            let field = match key & 7 {
                0 => Field::Varint(self.varint()?),
                1 => {
                    self.take(8)?;
                    Field::Fixed
                }
                2 => {
                    let n = usize::try_from(self.varint()?).map_err(|_| self.error("length overflows"))?;
                    Field::Bytes(self.take(n)?)
                }
                5 => {
                    self.take(4)?;
                    Field::Fixed
                }
                _ => return Err(self.error("unsupported wire type")),
            };
            Ok((key >> 3, field))
        })
    }
}

/// The length-delimited payloads of field `number` in `message`.
fn submessages(message: &[u8], number: u64) -> Result<Vec<&[u8]>, GraphError> {
    let mut out = Vec::new();
    let mut fields = Fields::new(message);
    while let Some(field) = fields.next() {
        if let (n, Field::Bytes(b)) = field?
            && n == number
        {
            out.push(b);
        }
    }
    Ok(out)
}

/// TensorFlow's `DT_FLOAT`.
const DT_FLOAT: u64 = 1;

fn tensor(node: &str, proto: &[u8]) -> Result<Array, GraphError> {
    let bad = |message: String| GraphError::Tensor { node: node.to_string(), message };
    let (mut dtype, mut shape, mut content, mut floats) = (0, Vec::new(), None, Vec::new());
    let mut fields = Fields::new(proto);
    while let Some(field) = fields.next() {
        match field? {
            (1, Field::Varint(v)) => dtype = v,
            (2, Field::Bytes(b)) => {
                for dim in submessages(b, 2)? {
                    let mut size = 0u64;
                    let mut dim_fields = Fields::new(dim);
                    while let Some(f) = dim_fields.next() {
                        if let (1, Field::Varint(v)) = f? {
                            size = v;
                        }
                    }
                    shape.push(usize::try_from(size).map_err(|_| bad("dimension overflows".into()))?);
                }
            }
            (4, Field::Bytes(b)) => content = Some(b),
            (5, Field::Bytes(b)) => {
                floats.extend(b.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            }
            _ => {}
        }
    }
    if dtype != DT_FLOAT {
        return Err(bad(format!("dtype {dtype}, only DT_FLOAT (1) is read")));
    }
    let count: usize = shape.iter().product();
    let values: Vec<f32> = match content {
        Some(raw) if raw.len() == 4 * count => {
            raw.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
        }
        Some(raw) => return Err(bad(format!("{} content bytes for shape {shape:?}", raw.len()))),
        // A Const of one repeated value stores it once in float_val.
        None if floats.len() == 1 => vec![floats[0]; count],
        None if floats.len() == count => floats,
        None => return Err(bad(format!("{} float_val entries for shape {shape:?}", floats.len()))),
    };
    Ok(Array { shape, values })
}

/// Every float Const of the graph, by node name.
pub fn constants(graph: &[u8]) -> Result<BTreeMap<String, Array>, GraphError> {
    let mut out = BTreeMap::new();
    for node in submessages(graph, 1)? {
        let (mut name, mut op, mut value) = (None, None, None);
        let mut fields = Fields::new(node);
        while let Some(field) = fields.next() {
            match field? {
                (1, Field::Bytes(b)) => name = Some(String::from_utf8_lossy(b).into_owned()),
                (2, Field::Bytes(b)) => op = Some(b),
                (5, Field::Bytes(entry)) => {
                    let mut entry_fields = Fields::new(entry);
                    let (mut key, mut attr) = (None, None);
                    while let Some(f) = entry_fields.next() {
                        match f? {
                            (1, Field::Bytes(k)) => key = Some(k),
                            (2, Field::Bytes(v)) => attr = Some(v),
                            _ => {}
                        }
                    }
                    if key == Some(b"value".as_slice()) {
                        value = attr.map(|a| submessages(a, 8)).transpose()?.and_then(|t| t.first().copied());
                    }
                }
                _ => {}
            }
        }
        if let (Some(name), Some(b"Const"), Some(proto)) = (name, op, value) {
            match tensor(&name, proto) {
                Ok(array) => {
                    out.insert(name, array);
                }
                // A network tensor we cannot read is an error; other constants (integer
                // shapes, strings) are not ours to read.
                Err(e) if name.starts_with("Actor/") => return Err(e),
                Err(_) => {}
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn varint(mut v: u64, out: &mut Vec<u8>) {
        loop {
            let byte = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                out.push(byte);
                return;
            }
            out.push(byte | 0x80);
        }
    }

    fn bytes_field(number: u64, payload: &[u8], out: &mut Vec<u8>) {
        varint(number << 3 | 2, out);
        varint(payload.len() as u64, out);
        out.extend_from_slice(payload);
    }

    /// A GraphDef with one Const node, encoded field by field from the proto definitions.
    pub(crate) fn const_node(name: &str, shape: &[usize], values: &[f32]) -> Vec<u8> {
        let mut tensor_shape = Vec::new();
        for &d in shape {
            let mut dim = Vec::new();
            varint(1 << 3, &mut dim);
            varint(d as u64, &mut dim);
            bytes_field(2, &dim, &mut tensor_shape);
        }
        let mut tensor = Vec::new();
        varint(1 << 3, &mut tensor);
        varint(DT_FLOAT, &mut tensor);
        bytes_field(2, &tensor_shape, &mut tensor);
        // A version number (field 3, varint) that the reader must skip.
        varint(3 << 3, &mut tensor);
        varint(7, &mut tensor);
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        bytes_field(4, &raw, &mut tensor);
        let mut attr_value = Vec::new();
        bytes_field(8, &tensor, &mut attr_value);
        let mut entry = Vec::new();
        bytes_field(1, b"value", &mut entry);
        bytes_field(2, &attr_value, &mut entry);
        let mut node = Vec::new();
        bytes_field(1, name.as_bytes(), &mut node);
        bytes_field(2, b"Const", &mut node);
        bytes_field(5, &entry, &mut node);
        let mut graph = Vec::new();
        bytes_field(1, &node, &mut graph);
        graph
    }

    #[test]
    fn a_const_node_reads_back_its_shape_and_values() {
        let mut graph = const_node("Actor/Weights/h1", &[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, -6.5]);
        graph.extend(const_node("Actor/Biases/b1", &[3], &[0.5, 0.25, 0.125]));
        let consts = constants(&graph).unwrap();
        assert_eq!(consts["Actor/Weights/h1"].shape, vec![2, 3]);
        assert_eq!(consts["Actor/Weights/h1"].values[5], -6.5);
        assert_eq!(consts["Actor/Biases/b1"].values, vec![0.5, 0.25, 0.125]);
    }

    #[test]
    fn truncated_graphs_and_short_tensors_are_typed_errors() {
        let graph = const_node("Actor/Weights/h1", &[2, 3], &[1.0; 6]);
        assert!(matches!(constants(&graph[..graph.len() - 3]), Err(GraphError::Wire { .. })));
        let short = const_node("Actor/Weights/h1", &[2, 3], &[1.0; 5]);
        assert!(matches!(constants(&short), Err(GraphError::Tensor { .. })));
        assert!(matches!(constants(&[0x0f]), Err(GraphError::Wire { .. })));
    }
}
