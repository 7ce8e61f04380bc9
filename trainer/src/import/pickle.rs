//! A reader for the subset of Python's pickle protocol 0 (the text protocol, Python 2's
//! default) that the seed's weight pickles use: `cPickle.dump([weights, biases], f)` of dicts of
//! NumPy arrays (seed `scripts/algo/cpo.py`, `get_weights`).
//!
//! Protocol 0 is documented in CPython's `Lib/pickletools.py`; the opcodes read here are
//! `(` MARK, `.` STOP, `N` NONE, `I` INT (also `I00`/`I01`, False/True), `S` STRING (a quoted
//! Python 2 string literal), `c` GLOBAL, `t` TUPLE, `l` LIST, `d` DICT, `a` APPEND, `s`
//! SETITEM, `R` REDUCE, `b` BUILD, `p` PUT and `g` GET. The reader never runs anything: a
//! GLOBAL is kept as its name, and REDUCE and BUILD as the calls they describe, which
//! [`super::numpy`] then recognises. Anything else is a typed error naming the byte offset.

use std::collections::BTreeMap;
use std::fmt;

/// A value on the pickle machine's stack.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `None`.
    None,
    /// `True` / `False`.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A Python 2 `str`: bytes.
    Bytes(Vec<u8>),
    /// A tuple.
    Tuple(Vec<Value>),
    /// A list.
    List(Vec<Value>),
    /// A dict with string keys (the only keys the seed's pickles hold).
    Dict(BTreeMap<String, Value>),
    /// `module.name`, not imported.
    Global {
        /// Module path.
        module: String,
        /// Attribute.
        name: String,
    },
    /// `callable(*args)`, not called.
    Reduce {
        /// What would be called.
        callable: Box<Value>,
        /// Its arguments (a tuple).
        args: Box<Value>,
    },
    /// `object.__setstate__(state)`, not applied.
    Build {
        /// The object.
        object: Box<Value>,
        /// Its state.
        state: Box<Value>,
    },
}

/// Why a pickle could not be read.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum PickleError {
    /// An opcode outside the protocol-0 subset above.
    UnsupportedOpcode {
        /// Byte offset of the opcode.
        offset: usize,
        /// The opcode byte.
        opcode: u8,
    },
    /// The file ends before STOP, or inside an opcode's argument.
    Truncated {
        /// Where the missing bytes were expected.
        offset: usize,
    },
    /// An opcode's argument is malformed, or the stack does not hold what it needs.
    Malformed {
        /// Byte offset of the opcode.
        offset: usize,
        /// What was wrong.
        message: String,
    },
    /// Bytes follow the STOP opcode.
    TrailingBytes {
        /// Offset of the first one.
        offset: usize,
    },
}

impl fmt::Display for PickleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PickleError::UnsupportedOpcode { offset, opcode } => write!(
                f,
                "byte {offset}: opcode {:?} (0x{opcode:02x}) is not in the protocol-0 subset this reader takes",
                char::from(*opcode)
            ),
            PickleError::Truncated { offset } => write!(f, "byte {offset}: the pickle ends early"),
            PickleError::Malformed { offset, message } => write!(f, "byte {offset}: {message}"),
            PickleError::TrailingBytes { offset } => write!(f, "byte {offset}: bytes after the STOP opcode"),
        }
    }
}

impl std::error::Error for PickleError {}

/// An item of the machine's stack: a MARK, or a value with the memo key it was stored
/// under, if any. Python's memo holds references, so a BUILD on a memoised object changes
/// what a later GET returns (NumPy memoises a dtype before BUILD sets its byte order); the
/// key lets BUILD update the memo the same way.
enum Item {
    Mark,
    Value(Value, Option<i64>),
}

struct Machine<'a> {
    bytes: &'a [u8],
    at: usize,
    /// Offset of the opcode being run, for errors.
    opcode_at: usize,
    stack: Vec<Item>,
    memo: BTreeMap<i64, Value>,
}

impl<'a> Machine<'a> {
    fn malformed(&self, message: impl Into<String>) -> PickleError {
        PickleError::Malformed { offset: self.opcode_at, message: message.into() }
    }

    /// The argument line after the opcode, without its newline.
    fn line(&mut self) -> Result<&'a [u8], PickleError> {
        let rest = &self.bytes[self.at..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or(PickleError::Truncated { offset: self.bytes.len() })?;
        self.at += end + 1;
        Ok(&rest[..end])
    }

    fn text_line(&mut self) -> Result<&'a str, PickleError> {
        let line = self.line()?;
        std::str::from_utf8(line).map_err(|_| self.malformed("argument is not ASCII"))
    }

    fn push(&mut self, value: Value) {
        self.stack.push(Item::Value(value, None));
    }

    /// The top value and its memo key.
    fn pop_keyed(&mut self) -> Result<(Value, Option<i64>), PickleError> {
        match self.stack.pop() {
            Some(Item::Value(v, key)) => Ok((v, key)),
            Some(Item::Mark) => Err(self.malformed("a MARK where a value was expected")),
            None => Err(self.malformed("the stack is empty")),
        }
    }

    fn pop(&mut self) -> Result<Value, PickleError> {
        self.pop_keyed().map(|(v, _)| v)
    }

    fn top_keyed(&mut self) -> Result<(&mut Value, &mut Option<i64>), PickleError> {
        match self.stack.last_mut() {
            Some(Item::Value(v, key)) => Ok((v, key)),
            _ => Err(PickleError::Malformed {
                offset: self.opcode_at,
                message: "no value on the stack".into(),
            }),
        }
    }

    fn top(&mut self) -> Result<&mut Value, PickleError> {
        self.top_keyed().map(|(v, _)| v)
    }

    /// The values above the topmost MARK, which is removed.
    fn pop_to_mark(&mut self) -> Result<Vec<Value>, PickleError> {
        let mark = self
            .stack
            .iter()
            .rposition(|i| matches!(i, Item::Mark))
            .ok_or_else(|| self.malformed("no MARK on the stack"))?;
        // Everything after the topmost MARK is a value.
        let values = self
            .stack
            .drain(mark..)
            .filter_map(|i| match i {
                Item::Value(v, _) => Some(v),
                Item::Mark => None,
            })
            .collect();
        Ok(values)
    }

    fn set_items(&mut self, items: Vec<Value>) -> Result<(), PickleError> {
        if !items.len().is_multiple_of(2) {
            return Err(self.malformed("SETITEMS with an odd number of values"));
        }
        let mut pairs = Vec::new();
        let mut items = items.into_iter();
        while let (Some(key), Some(value)) = (items.next(), items.next()) {
            let Value::Bytes(key) = key else {
                return Err(self.malformed("a dict key that is not a string"));
            };
            let key = String::from_utf8(key).map_err(|_| self.malformed("a dict key that is not ASCII"))?;
            pairs.push((key, value));
        }
        match self.top()? {
            Value::Dict(dict) => {
                dict.extend(pairs);
                Ok(())
            }
            _ => Err(self.malformed("SETITEM on something that is not a dict")),
        }
    }

    fn run(mut self) -> Result<Value, PickleError> {
        loop {
            self.opcode_at = self.at;
            let &opcode = self.bytes.get(self.at).ok_or(PickleError::Truncated { offset: self.at })?;
            self.at += 1;
            match opcode {
                b'(' => self.stack.push(Item::Mark),
                b'.' => {
                    let value = self.pop()?;
                    if self.at != self.bytes.len() {
                        return Err(PickleError::TrailingBytes { offset: self.at });
                    }
                    return Ok(value);
                }
                b'N' => self.push(Value::None),
                b'I' => {
                    let value = match self.text_line()? {
                        "00" => Value::Bool(false),
                        "01" => Value::Bool(true),
                        text => {
                            Value::Int(text.parse().map_err(|_| self.malformed(format!("INT {text:?}")))?)
                        }
                    };
                    self.push(value);
                }
                b'S' => {
                    let line = self.line()?;
                    let value =
                        unquote(line).ok_or_else(|| self.malformed("STRING is not a quoted literal"))?;
                    self.push(Value::Bytes(value));
                }
                b'c' => {
                    let module = self.text_line()?.to_string();
                    let name = self.text_line()?.to_string();
                    self.push(Value::Global { module, name });
                }
                b't' => {
                    let items = self.pop_to_mark()?;
                    self.push(Value::Tuple(items));
                }
                b'l' => {
                    let items = self.pop_to_mark()?;
                    self.push(Value::List(items));
                }
                b'd' => {
                    let items = self.pop_to_mark()?;
                    self.push(Value::Dict(BTreeMap::new()));
                    self.set_items(items)?;
                }
                b'a' => {
                    let item = self.pop()?;
                    match self.top()? {
                        Value::List(list) => list.push(item),
                        _ => return Err(self.malformed("APPEND to something that is not a list")),
                    }
                }
                b's' => {
                    let value = self.pop()?;
                    let key = self.pop()?;
                    self.set_items(vec![key, value])?;
                }
                b'R' => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    self.push(Value::Reduce { callable: Box::new(callable), args: Box::new(args) });
                }
                b'b' => {
                    let state = self.pop()?;
                    let (object, key) = self.pop_keyed()?;
                    let built = Value::Build { object: Box::new(object), state: Box::new(state) };
                    if let Some(key) = key {
                        self.memo.insert(key, built.clone());
                    }
                    self.stack.push(Item::Value(built, key));
                }
                b'p' | b'g' => {
                    let key: i64 = {
                        let text = self.text_line()?;
                        text.parse().map_err(|_| self.malformed(format!("memo key {text:?}")))?
                    };
                    if opcode == b'p' {
                        let (value, memo_key) = self.top_keyed()?;
                        *memo_key = Some(key);
                        let value = value.clone();
                        self.memo.insert(key, value);
                    } else {
                        let value = self
                            .memo
                            .get(&key)
                            .cloned()
                            .ok_or_else(|| self.malformed(format!("GET {key} before PUT")))?;
                        self.stack.push(Item::Value(value, Some(key)));
                    }
                }
                _ => return Err(PickleError::UnsupportedOpcode { offset: self.opcode_at, opcode }),
            }
        }
    }
}

/// The bytes of a Python 2 string literal as `repr` writes it: in single or double quotes,
/// with `\\`, `\'`, `\"`, `\n`, `\r`, `\t` and `\xHH` escapes.
fn unquote(line: &[u8]) -> Option<Vec<u8>> {
    let (&quote, rest) = line.split_first()?;
    if !(quote == b'\'' || quote == b'"') || rest.last() != Some(&quote) {
        return None;
    }
    let body = &rest[..rest.len() - 1];
    let mut out = Vec::with_capacity(body.len());
    let mut i = 0;
    while i < body.len() {
        if body[i] != b'\\' {
            out.push(body[i]);
            i += 1;
            continue;
        }
        let escape = *body.get(i + 1)?;
        i += 2;
        out.push(match escape {
            b'\\' | b'\'' | b'"' => escape,
            b'n' => b'\n',
            b'r' => b'\r',
            b't' => b'\t',
            b'x' => {
                let hex = std::str::from_utf8(body.get(i..i + 2)?).ok()?;
                i += 2;
                u8::from_str_radix(hex, 16).ok()?
            }
            _ => return None,
        });
    }
    Some(out)
}

/// Reads a protocol-0 pickle into its value tree.
pub fn read(bytes: &[u8]) -> Result<Value, PickleError> {
    Machine { bytes, at: 0, opcode_at: 0, stack: Vec::new(), memo: BTreeMap::new() }.run()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[{'a': (1, True)}, None]` assembled from the opcode table of CPython's pickletools in
    /// the layout of the seed's pickles, which begin `(lp1\n(dp2\nS'h2'\np3\n`: MARK LIST
    /// PUT, MARK DICT PUT, STRING PUT, a tuple, SETITEM, APPEND.
    const SMALL: &[u8] = b"(lp1\n(dp2\nS'a'\np3\n(I1\nI01\ntp4\nsaNa.";

    #[test]
    fn reads_lists_dicts_tuples_ints_and_bools() {
        let value = read(SMALL).unwrap();
        let dict = BTreeMap::from([("a".to_string(), Value::Tuple(vec![Value::Int(1), Value::Bool(true)]))]);
        assert_eq!(value, Value::List(vec![Value::Dict(dict), Value::None]));
    }

    #[test]
    fn string_literals_unescape_as_python_2_writes_them() {
        assert_eq!(unquote(br"'a\'b\\c\n\x00\xff'").unwrap(), b"a'b\\c\n\x00\xff");
        assert_eq!(unquote(br#""it's""#).unwrap(), b"it's");
        assert_eq!(unquote(b"'open"), None);
        assert_eq!(unquote(br"'\q'"), None);
        assert_eq!(unquote(br"'\x4'"), None);
    }

    #[test]
    fn a_get_after_build_sees_the_built_object() {
        // REDUCE, PUT 1, BUILD, then GET 1: Python's memo holds the object BUILD changed.
        let value = read(b"(lp0\ncm\nf\n(tRp1\nI5\nbag1\na.").unwrap();
        let Value::List(items) = value else { panic!("{value:?}") };
        assert!(matches!(&items[1], Value::Build { .. }), "{items:?}");
        assert_eq!(items[0], items[1]);
    }

    #[test]
    fn memo_get_returns_what_put_stored() {
        // A list holding the same tuple twice, the second time through GET.
        let value = read(b"(lp0\n(I7\ntp1\nag1\na.").unwrap();
        let tuple = Value::Tuple(vec![Value::Int(7)]);
        assert_eq!(value, Value::List(vec![tuple.clone(), tuple]));
    }

    #[test]
    fn bad_pickles_are_typed_errors_with_offsets() {
        // Protocol 2 starts with PROTO 0x80.
        assert_eq!(read(b"\x80\x02]q\x00."), Err(PickleError::UnsupportedOpcode { offset: 0, opcode: 0x80 }));
        assert_eq!(read(b"(lp1\n"), Err(PickleError::Truncated { offset: 5 }));
        assert_eq!(read(b"(lp1"), Err(PickleError::Truncated { offset: 4 }));
        assert!(matches!(read(b"Ix\n."), Err(PickleError::Malformed { offset: 0, .. })));
        assert!(matches!(read(b"a."), Err(PickleError::Malformed { offset: 0, .. })));
        assert!(matches!(read(b"g5\n."), Err(PickleError::Malformed { .. })));
        assert!(matches!(read(b"N.N"), Err(PickleError::TrailingBytes { offset: 2 })));
        assert!(matches!(read(b"(dI1\nI2\ns."), Err(PickleError::Malformed { .. })));
        assert!(matches!(read(b"t."), Err(PickleError::Malformed { .. })));
    }
}
