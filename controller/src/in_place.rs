//! A buffer that may or may not hold a value, filled where it lies.
//!
//! `Option<T>` of a large `T` (a gain, the CARE's checked weights) is filled by
//! building a `T` and moving it in: `get_or_insert_with(T::zeroed)` puts a whole `T` in the
//! caller's stack frame, on every call, whether or not the branch runs. [`InPlace`] keeps the
//! buffer and a mark of whether it holds a value, so filling it writes into the buffer and the
//! stack holds nothing of `T`.

/// A `T` buffer that holds a value ([`Self::get`] is `Some`) or not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InPlace<T> {
    buffer: T,
    holds: bool,
}

impl<T> InPlace<T> {
    /// Empty, with `buffer` as the storage to fill later.
    pub const fn empty(buffer: T) -> Self {
        InPlace {
            buffer,
            holds: false,
        }
    }

    /// The value, if the buffer holds one.
    pub fn get(&self) -> Option<&T> {
        if self.holds {
            Some(&self.buffer)
        } else {
            None
        }
    }

    /// True when the buffer holds no value.
    pub fn is_none(&self) -> bool {
        !self.holds
    }

    /// Drop the value (the buffer's contents stay, unreachable).
    pub fn clear(&mut self) {
        self.holds = false;
    }

    /// Fill the buffer by `fill`, in place: it holds a value when `fill` succeeds, none when
    /// it fails.
    pub fn fill_with<E>(&mut self, fill: impl FnOnce(&mut T) -> Result<(), E>) -> Result<&T, E> {
        self.holds = false;
        fill(&mut self.buffer)?;
        self.holds = true;
        Ok(&self.buffer)
    }

    /// Hold a copy of `value`.
    pub fn fill_from(&mut self, value: &T) -> &T
    where
        T: Clone,
    {
        self.buffer.clone_from(value);
        self.holds = true;
        &self.buffer
    }
}
