// The C ABI declared in teleecho_draco.h, over Draco's Encoder, Decoder and
// PointCloudBuilder. Nothing here changes what Draco writes: the encoder is configured
// exactly as the options say and Draco picks everything else.

#include "teleecho_draco.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <new>
#include <string>

#include "draco/attributes/geometry_attribute.h"
#include "draco/attributes/point_attribute.h"
#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "draco/core/decoder_buffer.h"
#include "draco/core/draco_types.h"
#include "draco/core/encoder_buffer.h"
#include "draco/point_cloud/point_cloud.h"
#include "draco/point_cloud/point_cloud_builder.h"

struct te_draco_cloud {
  std::unique_ptr<draco::PointCloud> cloud;
};

namespace {

void write_message(char *message, size_t message_len, const char *text) {
  if (message == nullptr || message_len == 0) {
    return;
  }
  const size_t n = std::min(std::strlen(text), message_len - 1);
  std::memcpy(message, text, n);
  message[n] = '\0';
}

int32_t fail(char *message, size_t message_len, int32_t code,
             const char *text) {
  write_message(message, message_len, text);
  return code;
}

// Runs `body`, turning every C++ exception into a status code.
template <typename Body>
int32_t guarded(char *message, size_t message_len, Body body) {
  try {
    return body();
  } catch (const std::bad_alloc &) {
    return fail(message, message_len, TE_DRACO_OUT_OF_MEMORY,
                "out of memory");
  } catch (const std::exception &e) {
    return fail(message, message_len, TE_DRACO_EXCEPTION, e.what());
  } catch (...) {
    return fail(message, message_len, TE_DRACO_EXCEPTION,
                "unknown C++ exception");
  }
}

}  // namespace

extern "C" int32_t te_draco_encode(const float *positions,
                                   const uint8_t *colours, uint32_t num_points,
                                   const te_draco_encode_options *options,
                                   uint8_t **out_data, size_t *out_len,
                                   char *message, size_t message_len) {
  return guarded(message, message_len, [&]() -> int32_t {
    if (positions == nullptr || options == nullptr || out_data == nullptr ||
        out_len == nullptr) {
      return fail(message, message_len, TE_DRACO_INVALID_ARGUMENT,
                  "null argument");
    }
    *out_data = nullptr;
    *out_len = 0;
    if (num_points == 0 ||
        num_points > static_cast<uint32_t>(std::numeric_limits<int32_t>::max())) {
      return fail(message, message_len, TE_DRACO_INVALID_ARGUMENT,
                  "point count out of range");
    }
    if (options->quantization_bits < 1 || options->quantization_bits > 30 ||
        options->encode_speed < 0 || options->encode_speed > 10 ||
        options->decode_speed < 0 || options->decode_speed > 10 ||
        options->method < TE_DRACO_METHOD_BY_SPEED ||
        options->method > TE_DRACO_METHOD_KD_TREE) {
      return fail(message, message_len, TE_DRACO_INVALID_ARGUMENT,
                  "encode option out of range");
    }

    draco::PointCloudBuilder builder;
    builder.Start(num_points);
    const int position = builder.AddAttribute(draco::GeometryAttribute::POSITION,
                                              3, draco::DT_FLOAT32);
    builder.SetAttributeValuesForAllPoints(position, positions,
                                           3 * sizeof(float));
    if (colours != nullptr) {
      const int colour = builder.AddAttribute(draco::GeometryAttribute::COLOR, 3,
                                              draco::DT_UINT8);
      builder.SetAttributeValuesForAllPoints(colour, colours, 3);
    }
    // No deduplication: the point count and (sequentially) the order are the caller's.
    const std::unique_ptr<draco::PointCloud> cloud = builder.Finalize(false);
    if (!cloud) {
      return fail(message, message_len, TE_DRACO_STATUS_ERROR,
                  "Draco could not build the point cloud");
    }

    draco::Encoder encoder;
    encoder.SetSpeedOptions(options->encode_speed, options->decode_speed);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION,
                                     options->quantization_bits);
    if (options->method != TE_DRACO_METHOD_BY_SPEED) {
      encoder.SetEncodingMethod(options->method);
    }
    draco::EncoderBuffer buffer;
    const draco::Status status =
        encoder.EncodePointCloudToBuffer(*cloud, &buffer);
    if (!status.ok()) {
      return fail(message, message_len, TE_DRACO_STATUS_ERROR,
                  status.error_msg());
    }
    const size_t size = buffer.size();
    uint8_t *data = static_cast<uint8_t *>(std::malloc(size > 0 ? size : 1));
    if (data == nullptr) {
      return fail(message, message_len, TE_DRACO_OUT_OF_MEMORY,
                  "out of memory");
    }
    if (size > 0) {
      std::memcpy(data, buffer.data(), size);
    }
    *out_data = data;
    *out_len = size;
    return TE_DRACO_OK;
  });
}

extern "C" void te_draco_buffer_free(uint8_t *data) { std::free(data); }

extern "C" int32_t te_draco_decode(const uint8_t *data, size_t len,
                                   te_draco_cloud **out_cloud, char *message,
                                   size_t message_len) {
  return guarded(message, message_len, [&]() -> int32_t {
    if (data == nullptr || out_cloud == nullptr) {
      return fail(message, message_len, TE_DRACO_INVALID_ARGUMENT,
                  "null argument");
    }
    *out_cloud = nullptr;
    draco::DecoderBuffer buffer;
    buffer.Init(reinterpret_cast<const char *>(data), len);
    draco::Decoder decoder;
    auto decoded = decoder.DecodePointCloudFromBuffer(&buffer);
    if (!decoded.ok()) {
      return fail(message, message_len, TE_DRACO_STATUS_ERROR,
                  decoded.status().error_msg());
    }
    std::unique_ptr<te_draco_cloud> cloud(new te_draco_cloud);
    cloud->cloud = std::move(decoded).value();
    if (!cloud->cloud) {
      return fail(message, message_len, TE_DRACO_STATUS_ERROR,
                  "Draco returned no point cloud");
    }
    *out_cloud = cloud.release();
    return TE_DRACO_OK;
  });
}

extern "C" uint32_t te_draco_cloud_num_points(const te_draco_cloud *cloud) {
  return cloud == nullptr ? 0 : cloud->cloud->num_points();
}

extern "C" int32_t te_draco_cloud_num_attributes(const te_draco_cloud *cloud) {
  return cloud == nullptr ? 0 : cloud->cloud->num_attributes();
}

extern "C" int32_t te_draco_cloud_attribute(const te_draco_cloud *cloud,
                                            int32_t attribute,
                                            te_draco_attribute_info *out_info) {
  if (cloud == nullptr || out_info == nullptr || attribute < 0 ||
      attribute >= cloud->cloud->num_attributes()) {
    return TE_DRACO_INVALID_ARGUMENT;
  }
  const draco::PointAttribute *att = cloud->cloud->attribute(attribute);
  if (att == nullptr) {
    return TE_DRACO_INVALID_ARGUMENT;
  }
  out_info->attribute_type = static_cast<int32_t>(att->attribute_type());
  out_info->data_type = static_cast<int32_t>(att->data_type());
  out_info->num_components = att->num_components();
  out_info->unique_id = att->unique_id();
  out_info->byte_stride = att->byte_stride();
  return TE_DRACO_OK;
}

extern "C" int32_t te_draco_cloud_copy_attribute(const te_draco_cloud *cloud,
                                                 int32_t attribute,
                                                 int32_t data_type,
                                                 int32_t num_components,
                                                 uint8_t *out, size_t out_len) {
  return guarded(nullptr, 0, [&]() -> int32_t {
    if (cloud == nullptr || out == nullptr || attribute < 0 ||
        attribute >= cloud->cloud->num_attributes()) {
      return TE_DRACO_INVALID_ARGUMENT;
    }
    const draco::PointAttribute *att = cloud->cloud->attribute(attribute);
    if (att == nullptr || att->buffer() == nullptr ||
        att->data_type() != data_type ||
        att->num_components() != num_components) {
      return TE_DRACO_INVALID_ARGUMENT;
    }
    const int64_t stride = att->byte_stride();
    const int64_t value_size =
        static_cast<int64_t>(num_components) *
        draco::DataTypeLength(static_cast<draco::DataType>(data_type));
    if (stride <= 0 || stride != value_size) {
      return TE_DRACO_INVALID_ARGUMENT;
    }
    const uint32_t num_points = cloud->cloud->num_points();
    const uint64_t want = static_cast<uint64_t>(num_points) *
                          static_cast<uint64_t>(stride);
    if (want != out_len) {
      return TE_DRACO_INVALID_ARGUMENT;
    }
    if (!att->is_mapping_identity() && att->indices_map_size() < num_points) {
      return TE_DRACO_INVALID_ARGUMENT;
    }
    const uint8_t *base = att->buffer()->data();
    const int64_t buffer_size = static_cast<int64_t>(att->buffer()->data_size());
    const int64_t offset = att->byte_offset();
    for (uint32_t i = 0; i < num_points; ++i) {
      const int64_t index = att->mapped_index(draco::PointIndex(i)).value();
      const int64_t at = offset + stride * index;
      if (offset < 0 || at < 0 || at > buffer_size - stride) {
        return TE_DRACO_INVALID_ARGUMENT;
      }
      std::memcpy(out + static_cast<size_t>(i) * static_cast<size_t>(stride),
                  base + at, static_cast<size_t>(stride));
    }
    return TE_DRACO_OK;
  });
}

extern "C" void te_draco_cloud_free(te_draco_cloud *cloud) { delete cloud; }
