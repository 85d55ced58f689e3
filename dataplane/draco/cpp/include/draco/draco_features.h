// Draco's build configuration, which Draco's CMake build generates as draco_features.h.
// The same switches as Draco 1.5.7's default CMake configuration (the one draco-rs built),
// except DRACO_MESH_COMPRESSION_SUPPORTED: it only enables mesh decoding in decode.cc, and
// teleecho-cloud refuses mesh streams before Draco sees them. Point-cloud encoding still
// compiles Draco's mesh encoders (expert_encode.cc references them unconditionally).

#ifndef DRACO_FEATURES_H_
#define DRACO_FEATURES_H_

#define DRACO_POINT_CLOUD_COMPRESSION_SUPPORTED
#define DRACO_NORMAL_ENCODING_SUPPORTED
#define DRACO_STANDARD_EDGEBREAKER_SUPPORTED
#define DRACO_PREDICTIVE_EDGEBREAKER_SUPPORTED
#define DRACO_BACKWARDS_COMPATIBILITY_SUPPORTED
#define DRACO_ATTRIBUTE_INDICES_DEDUPLICATION_SUPPORTED
#define DRACO_ATTRIBUTE_VALUES_DEDUPLICATION_SUPPORTED

#endif  // DRACO_FEATURES_H_
