//! NumPy arrays inside a pickle. NumPy pickles an `ndarray` as
//! `_reconstruct(ndarray, (0,), 'b')` followed by BUILD with the state
//! `(version, shape, dtype, is_fortran, raw_bytes)`, and a `dtype` as `dtype('f4', 0, 1)`
//! followed by BUILD with `(version, byte_order, ...)` (NumPy `ndarray.__reduce__` and
//! `dtype.__reduce__`, `numpy/core/src/multiarray/methods.c` and `descriptor.c`).

use super::pickle::Value;
use crate::params::Dense;

/// A float array read from a pickle, in C (row-major) order.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    /// Dimensions.
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values.
    pub values: Vec<f32>,
}

/// Why a pickled value is not an array we read.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum ArrayError {
    /// Not the `_reconstruct` + BUILD structure of an `ndarray`.
    NotAnArray(String),
    /// An element type other than float32 or float64, or a byte order other than `<` / `>`.
    UnsupportedDtype(String),
    /// Fortran (column-major) order.
    FortranOrder,
    /// The raw bytes do not hold shape x element size.
    SizeMismatch {
        /// Bytes expected.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
}

impl std::fmt::Display for ArrayError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ArrayError::NotAnArray(what) => write!(f, "not a pickled NumPy array: {what}"),
            ArrayError::UnsupportedDtype(what) => {
                write!(f, "unsupported NumPy dtype {what} (float32 or float64 only)")
            }
            ArrayError::FortranOrder => write!(f, "a Fortran-ordered array (only C order is read)"),
            ArrayError::SizeMismatch { expected, found } => {
                write!(f, "the array's data has {found} bytes, its shape needs {expected}")
            }
        }
    }
}

impl std::error::Error for ArrayError {}

fn is_global(value: &Value, modules: &[&str], wanted: &str) -> bool {
    matches!(value, Value::Global { module, name } if modules.contains(&module.as_str()) && name == wanted)
}

/// NumPy 1.x writes `numpy.core.multiarray`, NumPy 2 `numpy._core.multiarray`.
const MULTIARRAY: [&str; 2] = ["numpy.core.multiarray", "numpy._core.multiarray"];

/// Element size and byte order of a pickled dtype.
fn dtype(value: &Value) -> Result<(usize, bool), ArrayError> {
    let not = |what: &str| ArrayError::NotAnArray(format!("dtype: {what}"));
    let Value::Build { object, state } = value else { return Err(not("no BUILD")) };
    let Value::Reduce { callable, args } = object.as_ref() else { return Err(not("no REDUCE")) };
    if !is_global(callable, &["numpy"], "dtype") {
        return Err(not("not numpy.dtype"));
    }
    let Value::Tuple(args) = args.as_ref() else { return Err(not("arguments")) };
    let Some(Value::Bytes(kind)) = args.first() else { return Err(not("type code")) };
    let Value::Tuple(state) = state.as_ref() else { return Err(not("state")) };
    let Some(Value::Bytes(order)) = state.get(1) else { return Err(not("byte order")) };
    let kind = String::from_utf8_lossy(kind).into_owned();
    let size = match kind.as_str() {
        "f4" => 4,
        "f8" => 8,
        _ => return Err(ArrayError::UnsupportedDtype(kind)),
    };
    match order.as_slice() {
        b"<" => Ok((size, false)),
        b">" => Ok((size, true)),
        other => Err(ArrayError::UnsupportedDtype(format!(
            "{kind} with byte order {:?}",
            String::from_utf8_lossy(other)
        ))),
    }
}

/// The array a pickled `ndarray` holds, as f32 (float64 values are rounded to nearest).
pub fn array(value: &Value) -> Result<Array, ArrayError> {
    let not = |what: &str| ArrayError::NotAnArray(what.to_string());
    let Value::Build { object, state } = value else { return Err(not("no BUILD")) };
    let Value::Reduce { callable, args } = object.as_ref() else { return Err(not("no REDUCE")) };
    let Value::Tuple(args) = args.as_ref() else { return Err(not("_reconstruct arguments")) };
    if !is_global(callable, &MULTIARRAY, "_reconstruct")
        || !args.first().is_some_and(|c| is_global(c, &["numpy"], "ndarray"))
    {
        return Err(not("not numpy's _reconstruct of an ndarray"));
    }
    let Value::Tuple(state) = state.as_ref() else { return Err(not("state is not a tuple")) };
    let [_version, Value::Tuple(shape), dtype_value, Value::Bool(fortran), Value::Bytes(data)] =
        state.as_slice()
    else {
        return Err(not("state is not (version, shape, dtype, is_fortran, data)"));
    };
    let shape = shape
        .iter()
        .map(|d| match d {
            Value::Int(n) => usize::try_from(*n).map_err(|_| not("negative dimension")),
            _ => Err(not("dimension is not an integer")),
        })
        .collect::<Result<Vec<usize>, _>>()?;
    let (size, big_endian) = dtype(dtype_value)?;
    if *fortran && shape.iter().filter(|&&d| d > 1).count() > 1 {
        return Err(ArrayError::FortranOrder);
    }
    let count =
        shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d)).ok_or_else(|| not("shape overflows"))?;
    let expected = count.checked_mul(size).ok_or_else(|| not("shape overflows"))?;
    if data.len() != expected {
        return Err(ArrayError::SizeMismatch { expected, found: data.len() });
    }
    let values = data
        .chunks_exact(size)
        .map(|c| match (size, big_endian) {
            (4, false) => f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
            (4, true) => f32::from_be_bytes([c[0], c[1], c[2], c[3]]),
            (_, false) => f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]) as f32,
            (_, true) => f64::from_be_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]) as f32,
        })
        .collect();
    Ok(Array { shape, values })
}

/// A dense layer from a matrix stored inputs x outputs, as TensorFlow's `matmul(x, W)` keeps
/// it (the seed's pickles and graph), transposed to our outputs x inputs rows.
pub fn dense_from_stored(weights: &Array, bias: Vec<f32>) -> Dense {
    let (rows, cols) = (weights.shape[0], weights.shape[1]);
    let transposed = (0..cols).flat_map(|c| (0..rows).map(move |r| weights.values[r * cols + c])).collect();
    Dense { inputs: rows, weights: transposed, bias }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::import::pickle::read;

    /// A protocol-0 pickle of a float32 array, laid out as NumPy 1.x under Python 2 writes
    /// it (the opcodes of the seed's `weights_actor*.p`), data given as raw little-endian bytes.
    pub(crate) fn pickled_array(shape: &[usize], data: &[u8], kind: &str, order: &str) -> String {
        let dims: String = shape.iter().map(|d| format!("I{d}\n")).collect();
        let escaped: String = data.iter().map(|b| format!("\\x{b:02x}")).collect();
        format!(
            "cnumpy.core.multiarray\n_reconstruct\n(cnumpy\nndarray\n(I0\ntS'b'\ntR(I1\n({dims}tcnumpy\ndtype\n\
             (S'{kind}'\nI0\nI1\ntR(I3\nS'{order}'\nNNNI-1\nI-1\nI0\ntbI00\nS'{escaped}'\ntb"
        )
    }

    fn f32_bytes(values: &[f32]) -> Vec<u8> {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    #[test]
    fn a_float32_array_reads_in_c_order() {
        let values = [1.0f32, -2.5, 0.125, 3.0e-8, f32::MAX, -0.0];
        let text = pickled_array(&[2, 3], &f32_bytes(&values), "f4", "<") + ".";
        let array = array(&read(text.as_bytes()).unwrap()).unwrap();
        assert_eq!(array.shape, vec![2, 3]);
        assert_eq!(array.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), values.map(f32::to_bits));
    }

    #[test]
    fn big_endian_and_float64_arrays_convert() {
        let be: Vec<u8> = [1.5f32, -4.0].iter().flat_map(|v| v.to_be_bytes()).collect();
        let text = pickled_array(&[2], &be, "f4", ">") + ".";
        assert_eq!(array(&read(text.as_bytes()).unwrap()).unwrap().values, vec![1.5, -4.0]);
        let f8: Vec<u8> = [0.1f64, 2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let text = pickled_array(&[2], &f8, "f8", "<") + ".";
        assert_eq!(array(&read(text.as_bytes()).unwrap()).unwrap().values, vec![0.1f32, 2.0]);
    }

    #[test]
    fn wrong_dtype_size_and_shape_are_typed_errors() {
        let text = pickled_array(&[2], &[0; 8], "i4", "<") + ".";
        assert_eq!(array(&read(text.as_bytes()).unwrap()), Err(ArrayError::UnsupportedDtype("i4".into())));
        let text = pickled_array(&[3], &[0; 8], "f4", "<") + ".";
        assert_eq!(
            array(&read(text.as_bytes()).unwrap()),
            Err(ArrayError::SizeMismatch { expected: 12, found: 8 })
        );
        assert!(matches!(array(&Value::Int(3)), Err(ArrayError::NotAnArray(_))));
    }
}
