#pragma once
// Everything of deflash's C++ layer over Cyclone DDS. See entity.hpp for the lifetimes, qos.hpp and
// docs/qos.md for the per-topic QoS presets, fields.hpp for filling samples without copies, memory.hpp for
// processes that move multi-megabyte samples.
#include "deflash/dds/bus_types.hpp"
#include "deflash/dds/entity.hpp"
#include "deflash/dds/error.hpp"
#include "deflash/dds/fields.hpp"
#include "deflash/dds/memory.hpp"
#include "deflash/dds/qos.hpp"
#include "deflash/dds/reader.hpp"
#include "deflash/dds/writer.hpp"
