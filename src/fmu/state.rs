//! The byte encoding of saved FMU states: little-endian, fixed-width, no padding, so a
//! serialized state restores bit-identically on any little- or big-endian host.

use nalgebra::SVector;

use super::model::StateError;

/// Appends values to a state buffer.
#[derive(Debug, Default)]
pub struct StateWriter {
    bytes: Vec<u8>,
}

impl StateWriter {
    pub fn new() -> Self {
        Self::default()
    }

    /// Reuse `bytes` (cleared) so that repeated saves into one FMU state do not reallocate.
    pub fn reusing(mut bytes: Vec<u8>) -> Self {
        bytes.clear();
        Self { bytes }
    }

    pub fn u8(&mut self, value: u8) {
        self.bytes.push(value);
    }

    pub fn u32(&mut self, value: u32) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    pub fn u64(&mut self, value: u64) {
        self.bytes.extend_from_slice(&value.to_le_bytes());
    }

    /// The exact bit pattern (`-0.0` included). No valid state holds a NaN or an infinity:
    /// [`StateReader::f64`] refuses them.
    pub fn f64(&mut self, value: f64) {
        self.u64(value.to_bits());
    }

    pub fn bool(&mut self, value: bool) {
        self.u8(u8::from(value));
    }

    pub fn vector<const N: usize>(&mut self, vector: &SVector<f64, N>) {
        for &value in vector.iter() {
            self.f64(value);
        }
    }

    /// A length-prefixed byte string.
    pub fn bytes(&mut self, bytes: &[u8]) {
        let len = u32::try_from(bytes.len()).expect("state field longer than 4 GiB");
        self.u32(len);
        self.bytes.extend_from_slice(bytes);
    }

    pub fn len(&self) -> usize {
        self.bytes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }
}

/// Reads values back in the order they were written; every read checks the length.
#[derive(Debug)]
pub struct StateReader<'a> {
    rest: &'a [u8],
}

const TRUNCATED: StateError = StateError("the saved state is truncated");

impl<'a> StateReader<'a> {
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { rest: bytes }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], StateError> {
        if self.rest.len() < n {
            return Err(TRUNCATED);
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Ok(head)
    }

    fn array<const K: usize>(&mut self) -> Result<[u8; K], StateError> {
        let mut array = [0; K];
        array.copy_from_slice(self.take(K)?);
        Ok(array)
    }

    pub fn u8(&mut self) -> Result<u8, StateError> {
        Ok(self.array::<1>()?[0])
    }

    pub fn u32(&mut self) -> Result<u32, StateError> {
        Ok(u32::from_le_bytes(self.array()?))
    }

    pub fn u64(&mut self) -> Result<u64, StateError> {
        Ok(u64::from_le_bytes(self.array()?))
    }

    /// A finite number: every number of a valid state is (inputs and parameters are set
    /// finite, steps that would leave a non-finite state are discarded), so a NaN or an
    /// infinity means a corrupted state, which must not become outputs.
    pub fn f64(&mut self) -> Result<f64, StateError> {
        let value = f64::from_bits(self.u64()?);
        if value.is_finite() {
            Ok(value)
        } else {
            Err(StateError("the saved state holds a non-finite number"))
        }
    }

    pub fn bool(&mut self) -> Result<bool, StateError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(StateError("the saved state holds an invalid boolean")),
        }
    }

    pub fn vector<const N: usize>(&mut self) -> Result<SVector<f64, N>, StateError> {
        let mut vector = SVector::<f64, N>::zeros();
        for value in vector.iter_mut() {
            *value = self.f64()?;
        }
        Ok(vector)
    }

    pub fn bytes(&mut self) -> Result<&'a [u8], StateError> {
        let len = self.u32()? as usize;
        self.take(len)
    }

    /// Nothing is left to read (an optional field appended by a later version is absent).
    pub fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    /// Everything was read: trailing bytes mean the state was written by something else.
    pub fn finish(self) -> Result<(), StateError> {
        if self.rest.is_empty() {
            Ok(())
        } else {
            Err(StateError("the saved state has trailing bytes"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_keeps_bits() {
        let mut writer = StateWriter::new();
        writer.f64(-0.0);
        writer.bytes(b"guid");
        writer.bool(true);
        writer.vector(&SVector::<f64, 3>::new(1.0, 2.0, 3.0));
        let bytes = writer.into_bytes();

        let mut reader = StateReader::new(&bytes);
        assert_eq!(reader.f64().unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(reader.bytes().unwrap(), b"guid");
        assert!(reader.bool().unwrap());
        assert_eq!(reader.vector::<3>().unwrap(), SVector::<f64, 3>::new(1.0, 2.0, 3.0));
        reader.finish().unwrap();
    }

    #[test]
    fn non_finite_numbers_are_refused() {
        for value in [
            f64::NAN,
            f64::from_bits(0x7ff8_0000_dead_beef),
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let mut writer = StateWriter::new();
            writer.f64(value);
            let bytes = writer.into_bytes();
            assert_eq!(
                StateReader::new(&bytes).f64(),
                Err(StateError("the saved state holds a non-finite number"))
            );
        }
    }

    #[test]
    fn truncation_is_an_error_not_a_panic() {
        let mut reader = StateReader::new(&[1, 2, 3]);
        assert_eq!(reader.u64(), Err(TRUNCATED));
        let mut reader = StateReader::new(&[9, 0, 0, 0, 1]);
        assert_eq!(reader.bytes(), Err(TRUNCATED));
    }
}
