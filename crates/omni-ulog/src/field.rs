//! What a ULog message is made of: fields of ULog's basic types, fixed
//! arrays of them, and nested messages, each knowing its ULog type name
//! and its little-endian encoding. [`message!`](crate::message) declares a
//! message type from its fields.

/// A value that can be a field of a ULog message.
pub trait Field {
    /// The field's type as a format definition names it (`float`, `uint8_t[8]`, `esc_report[8]`).
    fn ulog_type() -> String;
    /// Appends the value, little endian, with no padding.
    fn put(&self, out: &mut Vec<u8>);
    /// Appends the format definitions this type needs (a nested message's, once each).
    fn formats(_acc: &mut Vec<String>) {}
}

macro_rules! basic {
    ($($t:ty => $name:literal),* $(,)?) => {$(
        impl Field for $t {
            fn ulog_type() -> String {
                $name.to_string()
            }
            fn put(&self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    )*};
}

basic!(u8 => "uint8_t", i8 => "int8_t", u16 => "uint16_t", i16 => "int16_t",
       u32 => "uint32_t", i32 => "int32_t", u64 => "uint64_t", i64 => "int64_t",
       f32 => "float", f64 => "double");

impl Field for bool {
    fn ulog_type() -> String {
        "bool".to_string()
    }
    fn put(&self, out: &mut Vec<u8>) {
        out.push(u8::from(*self));
    }
}

impl<T: Field, const L: usize> Field for [T; L] {
    fn ulog_type() -> String {
        format!("{}[{L}]", T::ulog_type())
    }
    fn put(&self, out: &mut Vec<u8>) {
        for v in self {
            v.put(out);
        }
    }
    fn formats(acc: &mut Vec<String>) {
        T::formats(acc);
    }
}

/// A ULog message type: a named format whose first field is `timestamp` (us).
pub trait Message: Field {
    /// The message's (topic's) name, as PX4 names it: `vehicle_attitude`.
    const NAME: &'static str;
    /// Its format definition: `name:type field;type field;...`.
    fn format() -> String;
}

/// Declares a ULog message: a struct of the fields in order (each a
/// [`Field`]), `Default`, and its [`Message`] impl under the given name.
#[macro_export]
macro_rules! message {
    ($(#[$m:meta])* pub struct $ty:ident = $name:literal {
        $($(#[$fm:meta])* pub $f:ident : $t:ty),* $(,)?
    }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct $ty {
            $($(#[$fm])* pub $f: $t),*
        }

        impl $crate::field::Field for $ty {
            fn ulog_type() -> String {
                $name.to_string()
            }
            fn put(&self, out: &mut Vec<u8>) {
                $($crate::field::Field::put(&self.$f, out);)*
            }
            fn formats(acc: &mut Vec<String>) {
                $(<$t as $crate::field::Field>::formats(acc);)*
                let own = <$ty as $crate::field::Message>::format();
                if !acc.contains(&own) {
                    acc.push(own);
                }
            }
        }

        impl $crate::field::Message for $ty {
            const NAME: &'static str = $name;
            fn format() -> String {
                let fields: &[String] = &[
                    $(format!("{} {}", <$t as $crate::field::Field>::ulog_type(), stringify!($f))),*
                ];
                format!("{}:{};", $name, fields.join(";"))
            }
        }
    };
}
