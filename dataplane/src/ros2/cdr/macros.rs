//! [`ros_message!`](crate::ros_message): a ROS 2 message type from its struct definition.

/// Defines a ROS 2 message struct and its CDR codec: [`CdrType`](crate::ros2::CdrType)
/// (fields written and read in declaration order, each field's errors prefixed with its
/// name) and [`CdrMessage`](crate::ros2::CdrMessage) (type name, limits, whole-message
/// encode and decode).
///
/// After the struct come its type name and, optionally, its
/// [`CdrLimits`](crate::ros2::CdrLimits) (default [`CdrLimits::DEFAULT`](crate::ros2::CdrLimits::DEFAULT))
/// and a type-level check `fn(&Self) -> Result<(), CdrError>` that the encoder runs before
/// writing and the decoder after reading (so both refuse the same values). Every field's
/// type must implement `CdrType`: the primitives, `String`, `Cow<'static, str>`,
/// `Vec<T>`, `[T; N]` and other message structs do; anything else fails to compile.
///
/// ```
/// use teleecho_dataplane::ros2::{CdrMessage, Header, Time};
///
/// teleecho_dataplane::ros_message! {
///     /// `sensor_msgs/msg/Temperature`. Layout: `header` (`Header`), then `temperature`
///     /// and `variance` float64, each aligned to 8.
///     #[derive(Debug, Clone, PartialEq, Default)]
///     pub struct Temperature {
///         /// When and where it was measured.
///         pub header: Header,
///         /// Degrees Celsius.
///         pub temperature: f64,
///         /// Variance, 0 if unknown.
///         pub variance: f64,
///     }
///     type_name = "sensor_msgs/msg/Temperature";
/// }
///
/// let reading = Temperature {
///     header: Header { stamp: Time::from_micros(1_500_000), frame_id: "probe".into() },
///     temperature: 36.6,
///     variance: 0.0,
/// };
/// let bytes = reading.encode_cdr()?;
/// assert_eq!(bytes.len(), 4 + 24 + 8 + 8); // header, stamp + "probe\0" padded to 24
/// assert_eq!(Temperature::decode_cdr(&bytes)?, reading);
/// # Ok::<(), teleecho_dataplane::ros2::CdrError>(())
/// ```
#[macro_export]
macro_rules! ros_message {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $(#[$field_meta:meta])*
                $field_vis:vis $field:ident : $ty:ty
            ),* $(,)?
        }
        type_name = $type_name:literal;
        $(limits = $limits:expr;)?
        $(check = $check:path;)?
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $(
                $(#[$field_meta])*
                $field_vis $field: $ty,
            )*
        }

        impl $crate::ros2::CdrType for $name {
            const MIN_WIRE_LEN: usize = {
                let mut len = 0;
                $(len += <$ty as $crate::ros2::CdrType>::MIN_WIRE_LEN;)*
                len
            };

            fn write(
                &self,
                w: &mut $crate::ros2::CdrWriter<'_>,
            ) -> ::core::result::Result<(), $crate::ros2::CdrError> {
                $($check(self)?;)?
                $(
                    $crate::ros2::CdrType::write(&self.$field, w)
                        .map_err(|e| e.in_field(::core::stringify!($field)))?;
                )*
                ::core::result::Result::Ok(())
            }

            fn read(
                r: &mut $crate::ros2::CdrReader<'_>,
            ) -> ::core::result::Result<Self, $crate::ros2::CdrError> {
                // Struct expressions evaluate their fields in the order written: wire order.
                let value = $name {
                    $(
                        $field: <$ty as $crate::ros2::CdrType>::read(r)
                            .map_err(|e| e.in_field(::core::stringify!($field)))?,
                    )*
                };
                $($check(&value)?;)?
                ::core::result::Result::Ok(value)
            }
        }

        impl $crate::ros2::CdrMessage for $name {
            const TYPE_NAME: &'static str = $type_name;
            $(const LIMITS: $crate::ros2::CdrLimits = $limits;)?
        }
    };
}
