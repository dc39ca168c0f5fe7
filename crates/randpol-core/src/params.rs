//! Flat parameter buffers with named, shaped views.
//!
//! Every trainable tensor of a model lives in one `Vec<f32>` (and its
//! gradient in a second one of the same length). Adam, gradient clipping and
//! checkpoints then work on plain slices, and the names give checkpoints and
//! exports their tensor keys.

use std::ops::Range;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamEntry {
    pub name: String,
    pub shape: Vec<usize>,
    pub offset: usize,
}

impl ParamEntry {
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn range(&self) -> Range<usize> {
        self.offset..self.offset + self.len()
    }
}

/// The layout of one flat buffer.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ParamLayout {
    pub entries: Vec<ParamEntry>,
    pub total: usize,
}

impl ParamLayout {
    /// Appends a tensor and returns its offset.
    pub fn push(&mut self, name: impl Into<String>, shape: &[usize]) -> usize {
        let offset = self.total;
        let e = ParamEntry {
            name: name.into(),
            shape: shape.to_vec(),
            offset,
        };
        self.total += e.len();
        self.entries.push(e);
        offset
    }

    pub fn get(&self, name: &str) -> Option<&ParamEntry> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// The contiguous range covered by every entry whose name starts with `prefix`.
    pub fn prefix_range(&self, prefix: &str) -> Range<usize> {
        let mut lo = usize::MAX;
        let mut hi = 0;
        for e in self.entries.iter().filter(|e| e.name.starts_with(prefix)) {
            lo = lo.min(e.offset);
            hi = hi.max(e.offset + e.len());
        }
        if lo == usize::MAX { 0..0 } else { lo..hi }
    }
}
