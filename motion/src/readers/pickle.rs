//! A small pickle virtual machine (protocols 2–5) that reads the motion pickles people have —
//! plain pickles of dicts of numpy arrays (GMT/GMR) and joblib dumps (PBHC/ASAP), including
//! joblib's raw array bytes that follow each `NumpyArrayWrapper` in the stream — without Python.
//!
//! Only data is reconstructed: dicts, lists, tuples, scalars, strings, bytes and numeric
//! ndarrays. Any other class becomes an opaque [`Value::Object`]; nothing is ever executed.

use std::collections::HashMap;

/// A numeric numpy array, values widened to f64, in C (row-major) order.
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
    /// numpy dtype string, e.g. `<f4`.
    pub dtype: String,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    List(Vec<Value>),
    Tuple(Vec<Value>),
    Dict(Vec<(Value, Value)>),
    Global {
        module: String,
        name: String,
    },
    Dtype(String),
    Array(NdArray),
    /// A class instance or reduce call that VMS does not interpret.
    Object {
        class: Box<Value>,
        args: Box<Value>,
        state: Box<Value>,
    },
    Mark,
}

impl Value {
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }
    /// Looks a string key up in a dict.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Value::Dict(items) => items
                .iter()
                .find(|(k, _)| k.as_str() == Some(key))
                .map(|(_, v)| v),
            _ => None,
        }
    }
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Float(f) => Some(*f),
            Value::Int(i) => Some(*i as f64),
            Value::Array(a) if a.data.len() == 1 => Some(a.data[0]),
            _ => None,
        }
    }
    pub fn kind(&self) -> &'static str {
        match self {
            Value::None => "None",
            Value::Bool(_) => "bool",
            Value::Int(_) => "int",
            Value::Float(_) => "float",
            Value::Str(_) => "str",
            Value::Bytes(_) => "bytes",
            Value::List(_) => "list",
            Value::Tuple(_) => "tuple",
            Value::Dict(_) => "dict",
            Value::Global { .. } => "class",
            Value::Dtype(_) => "dtype",
            Value::Array(_) => "ndarray",
            Value::Object { .. } => "object",
            Value::Mark => "mark",
        }
    }
}

/// Why a pickle could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PickleError {
    #[error("truncated at byte {0}")]
    Truncated(usize),
    #[error("unsupported opcode 0x{op:02x} at byte {pos}")]
    UnknownOpcode { op: u8, pos: usize },
    #[error("malformed pickle at byte {pos}: {msg}")]
    Malformed { pos: usize, msg: String },
}

struct Vm<'a> {
    buf: &'a [u8],
    pos: usize,
    stack: Vec<Value>,
    memo: HashMap<u32, Value>,
}

/// Parses a pickle (optionally a joblib dump) into a [`Value`].
pub fn parse(buf: &[u8]) -> Result<Value, PickleError> {
    Vm {
        buf,
        pos: 0,
        stack: Vec::new(),
        memo: HashMap::new(),
    }
    .run()
}

impl<'a> Vm<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], PickleError> {
        let end = self
            .pos
            .checked_add(n)
            .ok_or(PickleError::Truncated(self.pos))?;
        if end > self.buf.len() {
            return Err(PickleError::Truncated(self.buf.len()));
        }
        let s = &self.buf[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, PickleError> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, PickleError> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().unwrap()))
    }
    fn u32(&mut self) -> Result<u32, PickleError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, PickleError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn line(&mut self) -> Result<&'a str, PickleError> {
        let start = self.pos;
        let rel = self.buf[start..]
            .iter()
            .position(|&b| b == b'\n')
            .ok_or(PickleError::Truncated(self.buf.len()))?;
        self.pos = start + rel + 1;
        std::str::from_utf8(&self.buf[start..start + rel])
            .map_err(|_| self.malformed("non-UTF-8 text argument"))
    }
    fn malformed(&self, msg: &str) -> PickleError {
        PickleError::Malformed {
            pos: self.pos,
            msg: msg.to_string(),
        }
    }
    fn pop(&mut self) -> Result<Value, PickleError> {
        self.stack
            .pop()
            .ok_or_else(|| self.malformed("stack underflow"))
    }
    fn top(&mut self) -> Result<&mut Value, PickleError> {
        let pos = self.pos;
        self.stack.last_mut().ok_or(PickleError::Malformed {
            pos,
            msg: "stack underflow".into(),
        })
    }
    fn pop_mark(&mut self) -> Result<Vec<Value>, PickleError> {
        let m = self
            .stack
            .iter()
            .rposition(|v| matches!(v, Value::Mark))
            .ok_or_else(|| self.malformed("no MARK on the stack"))?;
        let items = self.stack.split_off(m + 1);
        self.stack.pop();
        Ok(items)
    }
    fn str_arg(&mut self, n: usize) -> Result<Value, PickleError> {
        let b = self.take(n)?;
        Ok(Value::Str(
            String::from_utf8(b.to_vec()).map_err(|_| self.malformed("invalid UTF-8 string"))?,
        ))
    }
    fn memo_get(&self, k: u32) -> Result<Value, PickleError> {
        self.memo
            .get(&k)
            .cloned()
            .ok_or_else(|| self.malformed(&format!("memo key {k} not found")))
    }

    fn run(mut self) -> Result<Value, PickleError> {
        loop {
            let op_pos = self.pos;
            let op = self.u8()?;
            match op {
                0x80 => {
                    self.u8()?; // PROTO
                }
                0x95 => {
                    self.u64()?; // FRAME: frames are transparent here
                }
                b'.' => return self.pop(), // STOP
                b'(' => self.stack.push(Value::Mark),
                b'0' => {
                    self.pop()?;
                }
                b'1' => {
                    self.pop_mark()?;
                }
                b'2' => {
                    let v = self.top()?.clone();
                    self.stack.push(v);
                }
                b'N' => self.stack.push(Value::None),
                0x88 => self.stack.push(Value::Bool(true)),
                0x89 => self.stack.push(Value::Bool(false)),
                b'J' => {
                    let v = i32::from_le_bytes(self.take(4)?.try_into().unwrap());
                    self.stack.push(Value::Int(v as i64));
                }
                b'K' => {
                    let v = self.u8()?;
                    self.stack.push(Value::Int(v as i64));
                }
                b'M' => {
                    let v = self.u16()?;
                    self.stack.push(Value::Int(v as i64));
                }
                0x8a => {
                    // LONG1
                    let n = self.u8()? as usize;
                    let b = self.take(n)?;
                    if n > 8 {
                        return Err(self.malformed("integer wider than 64 bits"));
                    }
                    let mut v: i64 = 0;
                    for (i, &x) in b.iter().enumerate() {
                        v |= (x as i64) << (8 * i);
                    }
                    if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                        v -= 1i64 << (8 * n);
                    }
                    self.stack.push(Value::Int(v));
                }
                b'I' => {
                    let l = self.line()?;
                    let v = match l {
                        "00" => Value::Bool(false),
                        "01" => Value::Bool(true),
                        _ => Value::Int(l.trim().parse().map_err(|_| self.malformed("bad INT"))?),
                    };
                    self.stack.push(v);
                }
                b'L' => {
                    let l = self.line()?.trim_end_matches('L');
                    self.stack.push(Value::Int(
                        l.parse().map_err(|_| self.malformed("bad LONG"))?,
                    ));
                }
                b'F' => {
                    let l = self.line()?;
                    self.stack.push(Value::Float(
                        l.trim().parse().map_err(|_| self.malformed("bad FLOAT"))?,
                    ));
                }
                b'G' => {
                    let v = f64::from_be_bytes(self.take(8)?.try_into().unwrap());
                    self.stack.push(Value::Float(v));
                }
                0x8c => {
                    let n = self.u8()? as usize;
                    let v = self.str_arg(n)?;
                    self.stack.push(v);
                }
                b'X' => {
                    let n = self.u32()? as usize;
                    let v = self.str_arg(n)?;
                    self.stack.push(v);
                }
                0x8d => {
                    let n = self.u64()? as usize;
                    let v = self.str_arg(n)?;
                    self.stack.push(v);
                }
                b'U' => {
                    // SHORT_BINSTRING (protocol-2 str): bytes decoded as latin-1
                    let n = self.u8()? as usize;
                    let b = self.take(n)?;
                    self.stack
                        .push(Value::Str(b.iter().map(|&c| c as char).collect()));
                }
                b'T' => {
                    let n = self.u32()? as usize;
                    let b = self.take(n)?;
                    self.stack
                        .push(Value::Str(b.iter().map(|&c| c as char).collect()));
                }
                b'C' => {
                    let n = self.u8()? as usize;
                    let b = self.take(n)?.to_vec();
                    self.stack.push(Value::Bytes(b));
                }
                b'B' => {
                    let n = self.u32()? as usize;
                    let b = self.take(n)?.to_vec();
                    self.stack.push(Value::Bytes(b));
                }
                0x8e | 0x96 => {
                    let n = self.u64()? as usize;
                    let b = self.take(n)?.to_vec();
                    self.stack.push(Value::Bytes(b));
                }
                b'}' => self.stack.push(Value::Dict(Vec::new())),
                b']' => self.stack.push(Value::List(Vec::new())),
                b')' => self.stack.push(Value::Tuple(Vec::new())),
                0x8f => self.stack.push(Value::List(Vec::new())), // EMPTY_SET (kept as a list)
                b'd' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::Dict(pairs(items, self.pos)?));
                }
                b'l' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::List(items));
                }
                b't' => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::Tuple(items));
                }
                0x91 => {
                    let items = self.pop_mark()?;
                    self.stack.push(Value::List(items)); // FROZENSET
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    if self.stack.len() < n {
                        return Err(self.malformed("stack underflow"));
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.stack.push(Value::Tuple(items));
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    match self.top()? {
                        Value::Dict(d) => d.push((k, v)),
                        _ => return Err(self.malformed("SETITEM on a non-dict")),
                    }
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    let pos = self.pos;
                    let new = pairs(items, pos)?;
                    match self.top()? {
                        Value::Dict(d) => d.extend(new),
                        _ => {
                            return Err(PickleError::Malformed {
                                pos,
                                msg: "SETITEMS on a non-dict".into(),
                            })
                        }
                    }
                }
                b'a' => {
                    let v = self.pop()?;
                    match self.top()? {
                        Value::List(l) => l.push(v),
                        _ => return Err(self.malformed("APPEND on a non-list")),
                    }
                }
                b'e' | 0x90 => {
                    let items = self.pop_mark()?;
                    let pos = self.pos;
                    match self.top()? {
                        Value::List(l) => l.extend(items),
                        _ => {
                            return Err(PickleError::Malformed {
                                pos,
                                msg: "APPENDS on a non-list".into(),
                            })
                        }
                    }
                }
                0x94 => {
                    let k = self.memo.len() as u32;
                    let v = self.top()?.clone();
                    self.memo.insert(k, v);
                }
                b'q' => {
                    let k = self.u8()? as u32;
                    let v = self.top()?.clone();
                    self.memo.insert(k, v);
                }
                b'r' => {
                    let k = self.u32()?;
                    let v = self.top()?.clone();
                    self.memo.insert(k, v);
                }
                b'p' => {
                    let k: u32 = self
                        .line()?
                        .trim()
                        .parse()
                        .map_err(|_| self.malformed("bad PUT"))?;
                    let v = self.top()?.clone();
                    self.memo.insert(k, v);
                }
                b'h' => {
                    let k = self.u8()? as u32;
                    let v = self.memo_get(k)?;
                    self.stack.push(v);
                }
                b'j' => {
                    let k = self.u32()?;
                    let v = self.memo_get(k)?;
                    self.stack.push(v);
                }
                b'g' => {
                    let k: u32 = self
                        .line()?
                        .trim()
                        .parse()
                        .map_err(|_| self.malformed("bad GET"))?;
                    let v = self.memo_get(k)?;
                    self.stack.push(v);
                }
                b'c' => {
                    let module = self.line()?.to_string();
                    let name = self.line()?.to_string();
                    self.stack.push(Value::Global { module, name });
                }
                0x93 => {
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (Value::Str(module), Value::Str(name)) => {
                            self.stack.push(Value::Global { module, name })
                        }
                        _ => return Err(self.malformed("STACK_GLOBAL needs two strings")),
                    }
                }
                b'R' => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    let v = reduce(callable, args).map_err(|m| self.malformed(&m))?;
                    self.stack.push(v);
                }
                0x81 => {
                    let args = self.pop()?;
                    let cls = self.pop()?;
                    self.stack.push(Value::Object {
                        class: Box::new(cls),
                        args: Box::new(args),
                        state: Box::new(Value::None),
                    });
                }
                0x92 => {
                    let _kwargs = self.pop()?;
                    let args = self.pop()?;
                    let cls = self.pop()?;
                    self.stack.push(Value::Object {
                        class: Box::new(cls),
                        args: Box::new(args),
                        state: Box::new(Value::None),
                    });
                }
                b'b' => {
                    let state = self.pop()?;
                    let obj = self.pop()?;
                    let built = self.build(obj, state)?;
                    self.stack.push(built);
                }
                _ => return Err(PickleError::UnknownOpcode { op, pos: op_pos }),
            }
        }
    }

    /// BUILD: applies `state` to `obj`; numpy arrays and dtypes are materialized here, and a
    /// joblib `NumpyArrayWrapper` reads its raw array bytes that follow in the stream.
    fn build(&mut self, obj: Value, state: Value) -> Result<Value, PickleError> {
        match obj {
            Value::Object { class, args, .. } => match class.as_ref() {
                Value::Global { module, name }
                    if name == "_reconstruct" && module.starts_with("numpy") =>
                {
                    self.build_ndarray(state)
                }
                Value::Global { module, name }
                    if module == "joblib.numpy_pickle" && name == "NumpyArrayWrapper" =>
                {
                    self.read_joblib_array(&state)
                }
                _ => Ok(Value::Object {
                    class,
                    args,
                    state: Box::new(state),
                }),
            },
            Value::Dtype(d) => {
                let code = d.trim_start_matches(['<', '>', '|', '=']).to_string();
                let order = match &state {
                    Value::Tuple(s) => s.get(1).and_then(|v| v.as_str()).unwrap_or("<").to_string(),
                    _ => "<".into(),
                };
                Ok(Value::Dtype(format!("{order}{code}")))
            }
            Value::Dict(mut d) => {
                if let Value::Dict(s) = state {
                    d.extend(s);
                }
                Ok(Value::Dict(d))
            }
            other => Ok(other),
        }
    }

    /// numpy's ndarray `__setstate__`: (version, shape, dtype, is_fortran, raw bytes or list).
    fn build_ndarray(&self, state: Value) -> Result<Value, PickleError> {
        let Value::Tuple(s) = state else {
            return Err(self.malformed("ndarray state is not a tuple"));
        };
        let (shape, dtype, fortran, raw) = match s.as_slice() {
            [_, shape, dtype, fortran, raw] => (shape, dtype, fortran, raw),
            [shape, dtype, fortran, raw] => (shape, dtype, fortran, raw),
            _ => return Err(self.malformed("ndarray state has an unexpected length")),
        };
        let shape = shape_of(shape)
            .ok_or_else(|| self.malformed("ndarray shape is not a tuple of ints"))?;
        let Value::Dtype(dtype) = dtype else {
            return Err(self.malformed("ndarray dtype missing"));
        };
        let fortran = matches!(fortran, Value::Bool(true) | Value::Int(1));
        let count = element_count(&shape).map_err(|m| self.malformed(&m))?;
        let data = match raw {
            Value::Bytes(b) => decode(b, dtype, count).map_err(|m| self.malformed(&m))?,
            Value::Str(s) => decode(
                &s.chars().map(|c| c as u8).collect::<Vec<_>>(),
                dtype,
                count,
            )
            .map_err(|m| self.malformed(&m))?,
            Value::List(l) => l.iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect(),
            _ => return Err(self.malformed("ndarray data is neither bytes nor a list")),
        };
        if data.len() != count {
            return Err(self.malformed("ndarray data length does not match its shape"));
        }
        let data = if fortran {
            fortran_to_c(&data, &shape).map_err(|m| self.malformed(&m))?
        } else {
            data
        };
        Ok(Value::Array(NdArray {
            shape,
            data,
            dtype: dtype.clone(),
        }))
    }

    /// joblib ≥ 0.12: after the wrapper's BUILD come one padding-length byte, that many padding
    /// bytes (alignment), then the array's raw bytes in the wrapper's `order`.
    fn read_joblib_array(&mut self, state: &Value) -> Result<Value, PickleError> {
        let shape = state
            .get("shape")
            .and_then(shape_of)
            .ok_or_else(|| self.malformed("joblib wrapper without shape"))?;
        let dtype = match state.get("dtype") {
            Some(Value::Dtype(d)) => d.clone(),
            _ => return Err(self.malformed("joblib wrapper without a numeric dtype")),
        };
        if dtype.ends_with('O') {
            return Err(self.malformed("object arrays in joblib files are not supported"));
        }
        let order_f = state.get("order").and_then(|v| v.as_str()) == Some("F");
        if matches!(
            state.get("numpy_array_alignment_bytes"),
            Some(Value::Int(_))
        ) {
            let pad = self.u8()? as usize;
            self.take(pad)?;
        }
        let count = element_count(&shape).map_err(|m| self.malformed(&m))?;
        let itemsize = itemsize(&dtype)
            .ok_or_else(|| self.malformed(&format!("unsupported dtype {dtype}")))?;
        let size = count.checked_mul(itemsize).ok_or_else(|| {
            self.malformed(&format!(
                "array of {count} × {itemsize} bytes cannot be addressed"
            ))
        })?;
        let bytes = self.take(size)?;
        let data = decode(bytes, &dtype, count).map_err(|m| self.malformed(&m))?;
        let data = if order_f {
            fortran_to_c(&data, &shape).map_err(|m| self.malformed(&m))?
        } else {
            data
        };
        Ok(Value::Array(NdArray { shape, data, dtype }))
    }
}

fn pairs(items: Vec<Value>, pos: usize) -> Result<Vec<(Value, Value)>, PickleError> {
    if !items.len().is_multiple_of(2) {
        return Err(PickleError::Malformed {
            pos,
            msg: "odd number of dict items".into(),
        });
    }
    let mut it = items.into_iter();
    let mut out = Vec::new();
    while let (Some(k), Some(v)) = (it.next(), it.next()) {
        out.push((k, v));
    }
    Ok(out)
}

/// REDUCE for the few callables that carry data; everything else stays opaque.
fn reduce(callable: Value, args: Value) -> Result<Value, String> {
    if let Value::Global { module, name } = &callable {
        if module == "_codecs" && name == "encode" {
            // protocol-2 bytes: _codecs.encode(str, 'latin1')
            if let Value::Tuple(a) = &args {
                if let Some(Value::Str(s)) = a.first() {
                    return Ok(Value::Bytes(s.chars().map(|c| c as u32 as u8).collect()));
                }
            }
            return Err("bad _codecs.encode arguments".into());
        }
        if module == "builtins" && name == "bytearray" {
            if let Value::Tuple(a) = &args {
                if let Some(Value::Bytes(b)) = a.first() {
                    return Ok(Value::Bytes(b.clone()));
                }
            }
        }
        if module.starts_with("numpy") && name == "dtype" {
            // numpy.dtype('f4', False, True); the byte order arrives with BUILD, native (little) until then
            if let Value::Tuple(a) = &args {
                if let Some(Value::Str(base)) = a.first() {
                    let order = if base.len() > 1 && base.starts_with(['<', '>', '|', '=']) {
                        ""
                    } else {
                        "<"
                    };
                    return Ok(Value::Dtype(format!("{order}{base}")));
                }
            }
        }
        if module.starts_with("numpy") && name == "scalar" {
            // numpy scalar: (dtype, raw bytes)
            if let Value::Tuple(a) = &args {
                if let [Value::Dtype(d), Value::Bytes(b)] = a.as_slice() {
                    let v = decode(b, d, 1)?;
                    return Ok(Value::Float(v[0]));
                }
            }
        }
    }
    Ok(Value::Object {
        class: Box::new(callable),
        args: Box::new(args),
        state: Box::new(Value::None),
    })
}

fn shape_of(v: &Value) -> Option<Vec<usize>> {
    match v {
        Value::Tuple(t) | Value::List(t) => t
            .iter()
            .map(|x| match x {
                Value::Int(i) if *i >= 0 => Some(*i as usize),
                _ => None,
            })
            .collect(),
        _ => None,
    }
}

/// The number of elements of an array of `shape`, or why it has none that can be stored (the
/// product overflows: a hostile shape must not wrap to a small count).
fn element_count(shape: &[usize]) -> Result<usize, String> {
    shape
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or_else(|| format!("array shape {shape:?} has more elements than can be addressed"))
}

fn itemsize(dtype: &str) -> Option<usize> {
    let code = dtype.trim_start_matches(['<', '>', '|', '=']);
    match code {
        "f8" | "i8" | "u8" => Some(8),
        "f4" | "i4" | "u4" => Some(4),
        "f2" | "i2" | "u2" => Some(2),
        "b1" | "i1" | "u1" | "?" => Some(1),
        _ => None,
    }
}

/// Decodes `count` little/big-endian numbers of a numpy dtype into f64.
fn decode(b: &[u8], dtype: &str, count: usize) -> Result<Vec<f64>, String> {
    let size = itemsize(dtype).ok_or_else(|| format!("unsupported dtype {dtype}"))?;
    let bytes = count
        .checked_mul(size)
        .ok_or_else(|| format!("array of {count} × {size} bytes cannot be addressed"))?;
    if b.len() < bytes {
        return Err(format!(
            "array data truncated: {} of {bytes} bytes",
            b.len()
        ));
    }
    let big = dtype.starts_with('>');
    let code = dtype.trim_start_matches(['<', '>', '|', '=']);
    let mut out = Vec::with_capacity(count);
    for c in b[..bytes].chunks_exact(size) {
        let mut a = [0u8; 8];
        a[..size].copy_from_slice(c);
        if big {
            a[..size].reverse();
        }
        let v = match code {
            "f8" => f64::from_le_bytes(a),
            "f4" => f32::from_le_bytes(a[..4].try_into().unwrap()) as f64,
            "f2" => half_to_f64(u16::from_le_bytes(a[..2].try_into().unwrap())),
            "i8" => i64::from_le_bytes(a) as f64,
            "u8" => u64::from_le_bytes(a) as f64,
            "i4" => i32::from_le_bytes(a[..4].try_into().unwrap()) as f64,
            "u4" => u32::from_le_bytes(a[..4].try_into().unwrap()) as f64,
            "i2" => i16::from_le_bytes(a[..2].try_into().unwrap()) as f64,
            "u2" => u16::from_le_bytes(a[..2].try_into().unwrap()) as f64,
            "i1" => a[0] as i8 as f64,
            _ => a[0] as f64,
        };
        out.push(v);
    }
    Ok(out)
}

fn half_to_f64(h: u16) -> f64 {
    let s = if h >> 15 == 1 { -1.0 } else { 1.0 };
    let e = ((h >> 10) & 0x1f) as i32;
    let m = (h & 0x3ff) as f64;
    match e {
        0 => s * m * 2f64.powi(-24),
        31 => {
            if m == 0.0 {
                s * f64::INFINITY
            } else {
                f64::NAN
            }
        }
        _ => s * (1.0 + m / 1024.0) * 2f64.powi(e - 15),
    }
}

/// A Fortran-order array's values in C order; refuses data whose length is not the shape's
/// element count (every index below then lies inside `out`).
fn fortran_to_c(data: &[f64], shape: &[usize]) -> Result<Vec<f64>, String> {
    if element_count(shape)? != data.len() {
        return Err(format!(
            "{} values for an array of shape {shape:?}",
            data.len()
        ));
    }
    let n = data.len();
    let mut out = vec![0.0; n];
    let nd = shape.len();
    let mut idx = vec![0usize; nd];
    for (k, v) in data.iter().enumerate() {
        // k enumerates Fortran order: first index fastest
        let mut rem = k;
        for d in 0..nd {
            idx[d] = rem % shape[d].max(1);
            rem /= shape[d].max(1);
        }
        let mut c = 0;
        for d in 0..nd {
            c = c * shape[d] + idx[d];
        }
        out[c] = *v;
    }
    Ok(out)
}
