//! The C ABI of cpp/teleecho_draco.h, declared by hand, and the only `unsafe` code of the
//! crate: each call is wrapped in a safe function whose arguments make it sound.
//!
//! Keep the declarations here and in the header in step (the types are all fixed-width
//! integers, pointers and one `#[repr(C)]` struct of them).

#![allow(unsafe_code)]

use std::ffi::c_char;
use std::ptr::{self, NonNull};

/// Status codes (`TE_DRACO_*`).
pub(crate) const OK: i32 = 0;
pub(crate) const STATUS_ERROR: i32 = 1;
pub(crate) const INVALID_ARGUMENT: i32 = 2;
pub(crate) const OUT_OF_MEMORY: i32 = 3;
pub(crate) const EXCEPTION: i32 = 4;

/// Bytes reserved for a message from C++.
const MESSAGE_LEN: usize = 256;

/// `te_draco_encode_options`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub(crate) struct RawEncodeOptions {
    pub(crate) quantization_bits: i32,
    pub(crate) encode_speed: i32,
    pub(crate) decode_speed: i32,
    pub(crate) method: i32,
}

/// `te_draco_attribute_info`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct RawAttributeInfo {
    pub(crate) attribute_type: i32,
    pub(crate) data_type: i32,
    pub(crate) num_components: i32,
    pub(crate) unique_id: u32,
    pub(crate) byte_stride: i64,
}

/// `te_draco_cloud` (opaque).
#[repr(C)]
pub(crate) struct RawCloud {
    _opaque: [u8; 0],
}

unsafe extern "C" {
    fn te_draco_encode(
        positions: *const f32,
        colours: *const u8,
        num_points: u32,
        options: *const RawEncodeOptions,
        out_data: *mut *mut u8,
        out_len: *mut usize,
        message: *mut c_char,
        message_len: usize,
    ) -> i32;
    fn te_draco_buffer_free(data: *mut u8);
    fn te_draco_decode(
        data: *const u8,
        len: usize,
        out_cloud: *mut *mut RawCloud,
        message: *mut c_char,
        message_len: usize,
    ) -> i32;
    fn te_draco_cloud_num_points(cloud: *const RawCloud) -> u32;
    fn te_draco_cloud_num_attributes(cloud: *const RawCloud) -> i32;
    fn te_draco_cloud_attribute(
        cloud: *const RawCloud,
        attribute: i32,
        out_info: *mut RawAttributeInfo,
    ) -> i32;
    fn te_draco_cloud_copy_attribute(
        cloud: *const RawCloud,
        attribute: i32,
        data_type: i32,
        num_components: i32,
        out: *mut u8,
        out_len: usize,
    ) -> i32;
    fn te_draco_cloud_free(cloud: *mut RawCloud);
}

/// A failed call: the status code and C++'s message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct RawError {
    pub(crate) code: i32,
    pub(crate) message: String,
}

fn message_of(buffer: &[c_char; MESSAGE_LEN]) -> String {
    let bytes: Vec<u8> = buffer
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// Encodes `positions` (and `colours`, as many) into a Draco bitstream. The caller checks
/// that the lengths match and that `positions.len()` fits `u32`.
pub(crate) fn encode(
    positions: &[[f32; 3]],
    colours: Option<&[[u8; 3]]>,
    options: &RawEncodeOptions,
) -> Result<Vec<u8>, RawError> {
    let Ok(num_points) = u32::try_from(positions.len()) else {
        return Err(RawError {
            code: INVALID_ARGUMENT,
            message: "too many points".into(),
        });
    };
    if colours.is_some_and(|c| c.len() != positions.len()) {
        return Err(RawError {
            code: INVALID_ARGUMENT,
            message: "one colour per point needed".into(),
        });
    }
    let colours_ptr = colours.map_or(ptr::null(), |c| c.as_ptr().cast::<u8>());
    let mut data: *mut u8 = ptr::null_mut();
    let mut len: usize = 0;
    let mut message = [0 as c_char; MESSAGE_LEN];
    // SAFETY: `positions` holds `num_points` x 3 contiguous f32 (`[f32; 3]` has no
    // padding) and `colours`, when given, as many x 3 bytes (length checked above); both
    // are only read during the call. `options`, `data`, `len` and `message` are valid for
    // the call, and `message` has the length passed. The shim catches every C++ exception.
    let code = unsafe {
        te_draco_encode(
            positions.as_ptr().cast::<f32>(),
            colours_ptr,
            num_points,
            options,
            &mut data,
            &mut len,
            message.as_mut_ptr(),
            MESSAGE_LEN,
        )
    };
    if code != OK {
        return Err(RawError {
            code,
            message: message_of(&message),
        });
    }
    let Some(data) = NonNull::new(data) else {
        return Err(RawError {
            code: STATUS_ERROR,
            message: "the encoder returned no buffer".into(),
        });
    };
    // SAFETY: on success the shim returns a malloc'd buffer of `len` initialised bytes
    // that nothing else references until it is freed below.
    let bytes = unsafe { std::slice::from_raw_parts(data.as_ptr(), len) }.to_vec();
    // SAFETY: `data` came from te_draco_encode and is freed exactly once; the slice that
    // borrowed it was copied and dropped above.
    unsafe { te_draco_buffer_free(data.as_ptr()) };
    Ok(bytes)
}

/// The bytes of a slice of [`crate::Component`] arrays, to be overwritten by
/// [`Cloud::copy_attribute`].
pub(crate) fn as_bytes_mut<T: crate::Component, const N: usize>(
    values: &mut [[T; N]],
) -> &mut [u8] {
    let len = std::mem::size_of_val(values);
    // SAFETY: `Component` is sealed and implemented only for `u8` and `f32`: arrays of them
    // have no padding and every bit pattern is a valid value, so the same memory may be
    // viewed and written as `len` bytes; the returned slice borrows `values` mutably for
    // its whole life, so nothing else can observe it meanwhile.
    unsafe { std::slice::from_raw_parts_mut(values.as_mut_ptr().cast::<u8>(), len) }
}

/// A decoded cloud owned by C++ and released on drop.
#[derive(Debug)]
pub(crate) struct Cloud {
    raw: NonNull<RawCloud>,
}

// SAFETY: a decoded cloud is plain data owned by this handle alone; the shim's accessors
// only read it, and nothing in it refers to thread-local state.
unsafe impl Send for Cloud {}
// SAFETY: every method takes `&self` and only reads the cloud (no interior mutability on
// the C++ side), so concurrent reads are fine.
unsafe impl Sync for Cloud {}

impl Cloud {
    /// Decodes a Draco point-cloud bitstream.
    pub(crate) fn decode(bytes: &[u8]) -> Result<Self, RawError> {
        let mut raw: *mut RawCloud = ptr::null_mut();
        let mut message = [0 as c_char; MESSAGE_LEN];
        // SAFETY: `bytes` is valid for reads of `bytes.len()` bytes during the call (Draco
        // does not keep the pointer: the decoded cloud owns copies), and is non-null even
        // when empty. `raw` and `message` are valid for writes, `message` of the length
        // passed. The shim catches every C++ exception.
        let code = unsafe {
            te_draco_decode(
                bytes.as_ptr(),
                bytes.len(),
                &mut raw,
                message.as_mut_ptr(),
                MESSAGE_LEN,
            )
        };
        if code != OK {
            return Err(RawError {
                code,
                message: message_of(&message),
            });
        }
        NonNull::new(raw).map(|raw| Cloud { raw }).ok_or(RawError {
            code: STATUS_ERROR,
            message: "the decoder returned no cloud".into(),
        })
    }

    /// Points in the cloud.
    pub(crate) fn num_points(&self) -> u32 {
        // SAFETY: `self.raw` is a live cloud from te_draco_decode (freed only on drop).
        unsafe { te_draco_cloud_num_points(self.raw.as_ptr()) }
    }

    /// Attributes in the cloud.
    pub(crate) fn num_attributes(&self) -> i32 {
        // SAFETY: as in `num_points`.
        unsafe { te_draco_cloud_num_attributes(self.raw.as_ptr()) }
    }

    /// Describes attribute `attribute`; `None` if there is no such attribute.
    pub(crate) fn attribute(&self, attribute: i32) -> Option<RawAttributeInfo> {
        let mut info = RawAttributeInfo::default();
        // SAFETY: `self.raw` is a live cloud; `info` is valid for one write. The shim
        // checks the attribute id.
        let code = unsafe { te_draco_cloud_attribute(self.raw.as_ptr(), attribute, &mut info) };
        (code == OK).then_some(info)
    }

    /// Copies attribute `attribute` of every point into `out`, which must hold exactly
    /// `num_points` values of `num_components` x `data_type`; the shim checks the type,
    /// the length and every read against the attribute's buffer.
    pub(crate) fn copy_attribute(
        &self,
        attribute: i32,
        data_type: i32,
        num_components: i32,
        out: &mut [u8],
    ) -> Result<(), i32> {
        // SAFETY: `self.raw` is a live cloud; `out` is valid for writes of `out.len()`
        // bytes during the call, and the shim writes only inside that length.
        let code = unsafe {
            te_draco_cloud_copy_attribute(
                self.raw.as_ptr(),
                attribute,
                data_type,
                num_components,
                out.as_mut_ptr(),
                out.len(),
            )
        };
        if code == OK { Ok(()) } else { Err(code) }
    }
}

impl Drop for Cloud {
    fn drop(&mut self) {
        // SAFETY: `self.raw` came from te_draco_decode and is freed exactly once, here.
        unsafe { te_draco_cloud_free(self.raw.as_ptr()) }
    }
}
