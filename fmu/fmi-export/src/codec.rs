//! Little-endian encoding of plain values for FMU state serialization.

use crate::model::ModelError;

/// Appends values to a byte buffer.
#[derive(Debug)]
pub struct Writer<'a>(pub &'a mut Vec<u8>);

impl Writer<'_> {
    /// Appends an `f64`.
    pub fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends an `i32`.
    pub fn i32(&mut self, v: i32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a `u32`.
    pub fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a `u8`.
    pub fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    /// Appends a `bool` as one byte.
    pub fn bool(&mut self, v: bool) {
        self.0.push(u8::from(v));
    }
}

/// Reads values back in the order they were written; every read checks the length.
#[derive(Debug)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], ModelError> {
        let end = self.pos.checked_add(N).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| ModelError("serialized state is truncated".into()))?;
        let mut out = [0u8; N];
        out.copy_from_slice(&self.bytes[self.pos..end]);
        self.pos = end;
        Ok(out)
    }

    /// Reads an `f64`.
    pub fn f64(&mut self) -> Result<f64, ModelError> {
        self.take::<8>().map(f64::from_le_bytes)
    }
    /// Reads an `i32`.
    pub fn i32(&mut self) -> Result<i32, ModelError> {
        self.take::<4>().map(i32::from_le_bytes)
    }
    /// Reads a `u32`.
    pub fn u32(&mut self) -> Result<u32, ModelError> {
        self.take::<4>().map(u32::from_le_bytes)
    }
    /// Reads a `u8`.
    pub fn u8(&mut self) -> Result<u8, ModelError> {
        self.take::<1>().map(|b| b[0])
    }
    /// Reads a `bool` written as one byte (0 or 1).
    pub fn bool(&mut self) -> Result<bool, ModelError> {
        match self.take::<1>()?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(ModelError(format!(
                "serialized state is corrupt: flag byte {b}"
            ))),
        }
    }
    /// Fails unless every byte was read.
    pub fn finish(&self) -> Result<(), ModelError> {
        if self.pos == self.bytes.len() {
            Ok(())
        } else {
            Err(ModelError(format!(
                "serialized state has {} unexpected trailing bytes",
                self.bytes.len() - self.pos
            )))
        }
    }
    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        &self.bytes[self.pos..]
    }
}
