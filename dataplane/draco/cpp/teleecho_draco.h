// The C ABI between teleecho-draco (Rust) and Google's Draco (C++): point clouds with one
// float32 x3 position attribute and an optional uint8 x3 colour attribute, encoded and
// decoded with Draco's own Encoder and Decoder. src/ffi.rs declares the same items by hand;
// keep the two in step.
//
// Every function catches every C++ exception (std::bad_alloc included) and reports it as
// a status code, so nothing unwinds into Rust. A message, when one is given, is written
// NUL-terminated into `message` (at most `message_len` bytes, truncated if longer).

#ifndef TELEECHO_DRACO_H_
#define TELEECHO_DRACO_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Status codes.
#define TE_DRACO_OK 0
// Draco returned an error status; the message is Draco's.
#define TE_DRACO_STATUS_ERROR 1
// An argument was out of range (null pointer, bad count or length, unknown attribute).
#define TE_DRACO_INVALID_ARGUMENT 2
// Draco ran out of memory (std::bad_alloc).
#define TE_DRACO_OUT_OF_MEMORY 3
// Draco threw another C++ exception; the message is its what().
#define TE_DRACO_EXCEPTION 4

// Encoding method: let Draco choose from the encode speed (10 sequential, else kd-tree).
#define TE_DRACO_METHOD_BY_SPEED (-1)
// Draco's POINT_CLOUD_SEQUENTIAL_ENCODING.
#define TE_DRACO_METHOD_SEQUENTIAL 0
// Draco's POINT_CLOUD_KD_TREE_ENCODING.
#define TE_DRACO_METHOD_KD_TREE 1

typedef struct te_draco_encode_options {
  // Position quantisation bits (Draco accepts 1..=30).
  int32_t quantization_bits;
  // Encode and decode speeds, 0..=10.
  int32_t encode_speed;
  int32_t decode_speed;
  // One of the TE_DRACO_METHOD_* values.
  int32_t method;
} te_draco_encode_options;

// Encodes `num_points` positions (`positions`: 3 * num_points floats) and, if `colours`
// is not null, as many RGB colours (3 * num_points bytes) into a Draco point-cloud
// bitstream. On success `*out_data` holds `*out_len` bytes to release with
// te_draco_buffer_free.
int32_t te_draco_encode(const float *positions, const uint8_t *colours,
                        uint32_t num_points,
                        const te_draco_encode_options *options,
                        uint8_t **out_data, size_t *out_len, char *message,
                        size_t message_len);

// Releases a buffer from te_draco_encode (null is allowed).
void te_draco_buffer_free(uint8_t *data);

// A decoded point cloud (opaque).
typedef struct te_draco_cloud te_draco_cloud;

// What a decoded attribute is.
typedef struct te_draco_attribute_info {
  // Draco's GeometryAttribute::Type (0 position, 1 normal, 2 colour, 3 tex coord,
  // 4 generic).
  int32_t attribute_type;
  // Draco's DataType (2 uint8, 9 float32, ...).
  int32_t data_type;
  int32_t num_components;
  uint32_t unique_id;
  // Bytes per value.
  int64_t byte_stride;
} te_draco_attribute_info;

// Decodes a Draco point-cloud bitstream. On success `*out_cloud` is a cloud to release
// with te_draco_cloud_free.
int32_t te_draco_decode(const uint8_t *data, size_t len,
                        te_draco_cloud **out_cloud, char *message,
                        size_t message_len);

// Points in a decoded cloud.
uint32_t te_draco_cloud_num_points(const te_draco_cloud *cloud);

// Attributes in a decoded cloud (ids 0..n).
int32_t te_draco_cloud_num_attributes(const te_draco_cloud *cloud);

// Describes attribute `attribute` (an id 0..num_attributes).
int32_t te_draco_cloud_attribute(const te_draco_cloud *cloud, int32_t attribute,
                                 te_draco_attribute_info *out_info);

// Copies the value of attribute `attribute` of every point, in point order, into `out`
// (`out_len` bytes). The attribute must have data type `data_type` and `num_components`
// components, and `out_len` must be num_points * its byte stride; every value's bytes are
// checked to lie inside the attribute's buffer before they are read.
int32_t te_draco_cloud_copy_attribute(const te_draco_cloud *cloud,
                                      int32_t attribute, int32_t data_type,
                                      int32_t num_components, uint8_t *out,
                                      size_t out_len);

// Releases a decoded cloud (null is allowed).
void te_draco_cloud_free(te_draco_cloud *cloud);

#ifdef __cplusplus
}  // extern "C"
#endif

#endif  // TELEECHO_DRACO_H_
