//! Why postcard rejected a part of a weights file, in this crate's own terms: postcard's
//! error type is an implementation detail of the format, not part of the public API.

/// What was wrong with a part that is not valid postcard for its type (or, when writing, why
/// a part could not be written).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Malformation {
    /// The bytes ran out inside the part.
    UnexpectedEnd,
    /// A variable-length integer is longer than its type allows.
    BadVarint,
    /// A bool byte other than 0 or 1.
    BadBool,
    /// A char that is not a Unicode scalar value.
    BadChar,
    /// A string that is not UTF-8.
    BadUtf8,
    /// An Option tag other than 0 or 1.
    BadOption,
    /// An enum discriminant no variant has.
    BadEnum,
    /// A length or other encoding that does not fit its type (e.g. a list longer than its
    /// capacity).
    BadEncoding,
    /// A value its type does not allow, as the type's own decoder says: for this format's
    /// enums (numeric kind, activation), a discriminant no variant has.
    InvalidValue,
    /// The output buffer was full while writing.
    BufferFull,
    /// Any other serde or postcard failure.
    Other,
}

impl Malformation {
    /// The reason behind a postcard error.
    pub(crate) fn of(error: postcard::Error) -> Self {
        use postcard::Error as E;
        match error {
            E::DeserializeUnexpectedEnd => Malformation::UnexpectedEnd,
            E::DeserializeBadVarint => Malformation::BadVarint,
            E::DeserializeBadBool => Malformation::BadBool,
            E::DeserializeBadChar => Malformation::BadChar,
            E::DeserializeBadUtf8 => Malformation::BadUtf8,
            E::DeserializeBadOption => Malformation::BadOption,
            E::DeserializeBadEnum => Malformation::BadEnum,
            E::DeserializeBadEncoding => Malformation::BadEncoding,
            E::SerdeDeCustom => Malformation::InvalidValue,
            E::SerializeBufferFull => Malformation::BufferFull,
            _ => Malformation::Other,
        }
    }
}

impl core::fmt::Display for Malformation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Malformation::UnexpectedEnd => "the bytes end inside it",
            Malformation::BadVarint => "a variable-length integer is too long for its type",
            Malformation::BadBool => "a bool is neither 0 nor 1",
            Malformation::BadChar => "a char is not a Unicode scalar value",
            Malformation::BadUtf8 => "a string is not UTF-8",
            Malformation::BadOption => "an option tag is neither 0 nor 1",
            Malformation::BadEnum => "an enum discriminant matches no variant",
            Malformation::BadEncoding => "a length or encoding does not fit its type",
            Malformation::InvalidValue => "a value its type does not allow",
            Malformation::BufferFull => "the output buffer is full",
            Malformation::Other => "postcard rejected it",
        })
    }
}

impl core::error::Error for Malformation {}
