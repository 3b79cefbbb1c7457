// PLY (Stanford polygon file format): ascii, binary_little_endian and binary_big_endian.
#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <unordered_set>
#include <utility>
#include <vector>

#include "cloud_assembly.hpp"
#include "deflash/core/error.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "file_access.hpp"
#include "scalar_type.hpp"
#include "text.hpp"

namespace deflash::io {
namespace {

using detail::ParsedNumber;
using detail::ScalarType;

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::Float32;  // of the value, or of each item of a list
  bool is_list = false;
  ScalarType count_type = ScalarType::UInt8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<PlyElement> elements;
  std::vector<std::pair<std::string, std::string>> units;  // property name, unit
  std::size_t data_offset = 0;
  std::size_t data_first_line = 0;
};

struct PlyTypeName {
  std::string_view name;
  ScalarType type;
};

// The first name of each type is the one written and quoted in messages.
constexpr PlyTypeName ply_type_names[] = {
    {"char", ScalarType::Int8},       {"uchar", ScalarType::UInt8},    {"short", ScalarType::Int16},
    {"ushort", ScalarType::UInt16},   {"int", ScalarType::Int32},      {"uint", ScalarType::UInt32},
    {"float", ScalarType::Float32},   {"double", ScalarType::Float64}, {"int8", ScalarType::Int8},
    {"uint8", ScalarType::UInt8},     {"int16", ScalarType::Int16},    {"uint16", ScalarType::UInt16},
    {"int32", ScalarType::Int32},     {"uint32", ScalarType::UInt32},  {"float32", ScalarType::Float32},
    {"float64", ScalarType::Float64},
};

bool ply_type_from_name(std::string_view name, ScalarType& type) {
  for (const auto& entry : ply_type_names)
    if (entry.name == name) {
      type = entry.type;
      return true;
    }
  return false;
}

std::string ply_type_name(ScalarType type) {
  for (const auto& entry : ply_type_names)
    if (entry.type == type) return std::string(entry.name);
  return "?";
}

// "vertex 3", "face 3", "'edge' element 3": how messages name one element of the data.
std::string element_instance(const std::string& element, std::uint64_t index) {
  if (element == "vertex" || element == "face") return element + " " + std::to_string(index);
  return "'" + element + "' element " + std::to_string(index);
}

std::string element_count(const std::string& element, std::uint64_t count) {
  if (element == "vertex") return std::to_string(count) + (count == 1 ? " vertex" : " vertices");
  if (element == "face") return std::to_string(count) + (count == 1 ? " face" : " faces");
  return std::to_string(count) + " '" + element + "' element" + (count == 1 ? "" : "s");
}

PlyHeader parse_header(const std::string& label, std::string_view bytes) {
  detail::LineCursor lines(bytes, 1);
  std::string_view line;
  if (!lines.next_line(line) || line != "ply") throw Error(label + ": not a PLY file (missing 'ply' magic)");

  PlyHeader header;
  bool format_seen = false;
  std::unordered_set<std::string> names_in_element;
  for (;;) {
    if (!lines.next_line(line)) throw Error(label + ": PLY header has no 'end_header' line");
    const std::string at = label + ": line " + std::to_string(lines.line_number()) + ": ";
    detail::WordCursor words(line);
    std::string_view keyword;
    if (!words.next(keyword)) continue;
    if (keyword == "end_header") break;
    if (keyword == "obj_info") continue;
    if (keyword == "comment") {
      // Our unit convention: "comment unit NAME UNIT..." (the unit may contain spaces, e.g. "mm / s").
      std::string_view word, name;
      if (words.next(word) && word == "unit" && words.next(name) && !words.rest().empty())
        header.units.emplace_back(std::string(name), std::string(words.rest()));
      continue;
    }
    const std::vector<std::string_view> rest = detail::split_words(words.rest());
    if (keyword == "format") {
      require(rest.size() == 2, at + "malformed format line '" + detail::excerpt(line) + "'");
      if (rest[0] == "ascii")
        header.format = PlyFormat::Ascii;
      else if (rest[0] == "binary_little_endian")
        header.format = PlyFormat::BinaryLittleEndian;
      else if (rest[0] == "binary_big_endian")
        header.format = PlyFormat::BinaryBigEndian;
      else
        throw Error(at + "unknown PLY format '" + detail::excerpt(rest[0]) +
                    "' (expected ascii, binary_little_endian or binary_big_endian)");
      require(rest[1] == "1.0" || rest[1] == "1", at + "unsupported PLY version '" + detail::excerpt(rest[1]) + "'");
      format_seen = true;
    } else if (keyword == "element") {
      require(rest.size() == 2, at + "malformed element line '" + detail::excerpt(line) + "'");
      PlyElement element;
      element.name = std::string(rest[0]);
      require(detail::parse_unsigned(rest[1], element.count) == ParsedNumber::Ok,
              at + "element '" + element.name + "' has count '" + detail::excerpt(rest[1]) +
                  "', not a non-negative integer");
      header.elements.push_back(std::move(element));
      names_in_element.clear();
    } else if (keyword == "property") {
      require(!header.elements.empty(), at + "property declared before any element");
      PlyProperty property;
      std::string_view type_name;
      if (!rest.empty() && rest[0] == "list") {
        require(rest.size() == 4, at + "malformed list property line '" + detail::excerpt(line) + "'");
        property.is_list = true;
        property.name = std::string(rest[3]);
        require(ply_type_from_name(rest[1], property.count_type),
                at + "unknown list count type '" + detail::excerpt(rest[1]) + "' for property '" + property.name + "'");
        require(detail::is_integer(property.count_type), at + "list count type '" + std::string(rest[1]) +
                                                             "' of property '" + property.name +
                                                             "' is not an integer type");
        type_name = rest[2];
      } else {
        require(rest.size() == 2, at + "malformed property line '" + detail::excerpt(line) + "'");
        property.name = std::string(rest[1]);
        type_name = rest[0];
      }
      require(ply_type_from_name(type_name, property.type),
              at + "unknown property type '" + detail::excerpt(type_name) + "' for property '" + property.name + "'");
      // A set, not a scan of the earlier names: a hostile header may declare millions of properties.
      require(names_in_element.insert(property.name).second,
              at + "element '" + header.elements.back().name + "' declares property '" + property.name + "' twice");
      header.elements.back().properties.push_back(std::move(property));
    } else {
      throw Error(at + "unexpected PLY header line '" + detail::excerpt(line) + "'");
    }
  }
  require(format_seen, label + ": PLY header has no 'format' line");
  header.data_offset = lines.offset();
  header.data_first_line = lines.line_number() + 1;
  return header;
}

// What the reader does with one property of the vertex or face element.
enum class Role : std::uint8_t { Coordinate, Attribute, FaceIndices, Skip };

struct PropertyPlan {
  Role role = Role::Skip;
  std::size_t slot = 0;  // axis (0..2) of a coordinate, index of an attribute
};

// Thrown by the data readers when the data runs out; the element loop names the element.
struct DataEnded {};

class BinaryData {
 public:
  // file_offset: where the data starts in the file, for messages.
  BinaryData(const std::string& label, std::string_view data, std::size_t file_offset, bool big_endian)
      : label_(label),
        file_offset_(file_offset),
        data_(reinterpret_cast<const unsigned char*>(data.data())),
        size_(data.size()),
        big_endian_(big_endian) {}

  // How many instances of an element the remaining bytes can hold, each list taken to hold at least
  // min_list_items: a bound for reserving memory that a lying count cannot inflate.
  std::uint64_t max_instances(const PlyElement& element, std::size_t min_list_items = 0) const {
    std::size_t smallest = 0;
    for (const auto& property : element.properties)
      smallest += property.is_list
                      ? detail::byte_size(property.count_type) + min_list_items * detail::byte_size(property.type)
                      : detail::byte_size(property.type);
    return smallest == 0 ? 0 : (size_ - position_) / smallest;
  }

  void begin(const PlyElement& element, std::uint64_t index) {
    element_ = &element;
    index_ = index;
  }
  void end() {}

  double value(const PlyProperty& property) {
    const std::size_t size = detail::byte_size(property.type);
    need(size);
    const double value = detail::load_as_double(property.type, data_ + position_, big_endian_);
    position_ += size;
    return value;
  }

  std::uint64_t list_count(const PlyProperty& property) {
    const std::size_t size = detail::byte_size(property.count_type);
    need(size);
    const std::int64_t count = detail::load_as_integer(property.count_type, data_ + position_, big_endian_);
    if (count < 0)
      throw Error(where() + element_instance(element_->name, index_) + " has a negative length (" +
                  std::to_string(count) + ") for list '" + property.name + "'");
    position_ += size;
    // Checked here so that a lying count fails at once instead of item by item.
    const auto items = static_cast<std::uint64_t>(count);
    if (items > (size_ - position_) / detail::byte_size(property.type)) throw DataEnded{};
    return items;
  }

  std::int64_t list_item_integer(const PlyProperty& property, std::uint64_t) {
    const std::size_t size = detail::byte_size(property.type);
    need(size);
    const std::int64_t value = detail::load_as_integer(property.type, data_ + position_, big_endian_);
    position_ += size;
    return value;
  }

  void skip(const PlyProperty& property) {
    if (property.is_list) {
      const std::uint64_t items = list_count(property);
      position_ += static_cast<std::size_t>(items) * detail::byte_size(property.type);
    } else {
      need(detail::byte_size(property.type));
      position_ += detail::byte_size(property.type);
    }
  }

  void skip_element(const PlyElement& element) {
    const bool has_list = std::any_of(element.properties.begin(), element.properties.end(),
                                      [](const PlyProperty& property) { return property.is_list; });
    std::uint64_t done = 0;
    if (has_list) {
      try {
        for (; done < element.count; ++done) {
          begin(element, done);
          for (const auto& property : element.properties) skip(property);
        }
        return;
      } catch (const DataEnded&) {
      }
    } else {
      // Without lists every instance has the same size: skipped in one step.
      std::size_t instance_bytes = 0;
      for (const auto& property : element.properties) instance_bytes += detail::byte_size(property.type);
      if (instance_bytes == 0) return;
      done = std::min<std::uint64_t>(element.count, (size_ - position_) / instance_bytes);
      position_ += static_cast<std::size_t>(done) * instance_bytes;
      if (done == element.count) return;
    }
    throw Error(label_ + ": header declares " + element_count(element.name, element.count) +
                " but the data ends after " + std::to_string(done) + " of them");
  }

  bool big_endian() const { return big_endian_; }
  std::uint64_t instances_available(std::size_t instance_bytes) const { return (size_ - position_) / instance_bytes; }
  // The next `bytes` bytes, which the caller has checked are there.
  const unsigned char* take(std::size_t bytes) {
    const unsigned char* block = data_ + position_;
    position_ += bytes;
    return block;
  }

  std::string where() const { return label_ + ": byte " + std::to_string(file_offset_ + position_) + ": "; }

 private:
  void need(std::size_t bytes) const {
    if (size_ - position_ < bytes) throw DataEnded{};
  }

  const std::string& label_;
  std::size_t file_offset_;
  const unsigned char* data_;
  std::size_t size_;
  std::size_t position_ = 0;
  bool big_endian_;
  const PlyElement* element_ = nullptr;
  std::uint64_t index_ = 0;
};

// One element per line, as the PLY format defines for ascii.
class AsciiData {
 public:
  AsciiData(const std::string& label, std::string_view text, std::size_t first_line)
      : label_(label), lines_(text, first_line) {}

  std::uint64_t max_instances(const PlyElement& element, std::size_t min_list_items = 0) const {
    // Every value takes a character and a separator (or the line break).
    std::size_t values = 0;
    for (const auto& property : element.properties) values += property.is_list ? 1 + min_list_items : 1;
    return lines_.bytes_left() / (2 * std::max<std::size_t>(values, 1)) + 1;
  }

  void begin(const PlyElement& element, std::uint64_t index) {
    std::string_view line;
    if (!lines_.next_nonblank_line(line)) throw DataEnded{};
    words_ = detail::WordCursor(line);
    element_ = &element;
    index_ = index;
  }

  void end() {
    std::string_view word;
    if (words_.next(word))
      throw Error(where() + element_instance(element_->name, index_) + " has more values than the header declares ('" +
                  detail::excerpt(word) + "' is left over)");
  }

  double value(const PlyProperty& property) {
    const std::string_view word = next_word([&] { return "property '" + property.name + "'"; });
    double value = 0;
    const ParsedNumber parsed = detail::parse_number(word, property.type, value);
    if (parsed != ParsedNumber::Ok) fail(parsed, word, property.type, "property " + property.name);
    return value;
  }

  std::uint64_t list_count(const PlyProperty& property) {
    const std::string_view word = next_word([&] { return "the length of list '" + property.name + "'"; });
    std::int64_t count = 0;
    const ParsedNumber parsed = detail::parse_integer(word, property.count_type, count);
    if (parsed != ParsedNumber::Ok) fail(parsed, word, property.count_type, "length of list " + property.name);
    if (count < 0)
      throw Error(where() + element_instance(element_->name, index_) + " has a negative length (" +
                  std::to_string(count) + ") for list '" + property.name + "'");
    return static_cast<std::uint64_t>(count);
  }

  std::int64_t list_item_integer(const PlyProperty& property, std::uint64_t item) {
    const std::string_view word =
        next_word([&] { return "item " + std::to_string(item) + " of list '" + property.name + "'"; });
    std::int64_t value = 0;
    const ParsedNumber parsed = detail::parse_integer(word, property.type, value);
    if (parsed != ParsedNumber::Ok) fail(parsed, word, property.type, "list " + property.name);
    return value;
  }

  void skip(const PlyProperty& property) {
    if (!property.is_list) {
      next_word([&] { return "property '" + property.name + "'"; });
      return;
    }
    const std::uint64_t items = list_count(property);
    for (std::uint64_t item = 0; item < items; ++item)
      next_word([&] { return "item " + std::to_string(item) + " of list '" + property.name + "'"; });
  }

  void skip_element(const PlyElement& element) {
    if (element.properties.empty()) return;
    std::string_view line;
    for (std::uint64_t i = 0; i < element.count; ++i)
      if (!lines_.next_nonblank_line(line))
        throw Error(label_ + ": header declares " + element_count(element.name, element.count) +
                    " but the data ends after " + std::to_string(i) + " of them");
  }

  std::string where() const { return label_ + ": line " + std::to_string(lines_.line_number()) + ": "; }

 private:
  // `what` is only called to word the error: no string is built per value.
  template <class What>
  std::string_view next_word(What what) {
    std::string_view word;
    if (!words_.next(word)) throw Error(where() + element_instance(element_->name, index_) + " is missing " + what());
    return word;
  }

  [[noreturn]] void fail(ParsedNumber parsed, std::string_view word, ScalarType type, const std::string& what) const {
    const std::string context = " (" + what + " of " + element_instance(element_->name, index_) + ")";
    if (parsed == ParsedNumber::OutOfRange)
      throw Error(where() + "'" + detail::excerpt(word) + "' is out of range for " + ply_type_name(type) + context);
    throw Error(where() + "'" + detail::excerpt(word) + "' is not " +
                (detail::is_integer(type) ? "an integer" : "a number") + context);
  }

  const std::string& label_;
  detail::LineCursor lines_;
  detail::WordCursor words_;
  const PlyElement* element_ = nullptr;
  std::uint64_t index_ = 0;
};

class PlyReader {
 public:
  PlyReader(const std::string& label, const PlyHeader& header) : label_(label), header_(header) {}

  ReadResult read(std::string_view data) {
    plan();
    if (header_.format == PlyFormat::Ascii) {
      AsciiData source(label_, data, header_.data_first_line);
      read_elements(source);
    } else {
      BinaryData source(label_, data, header_.data_offset, header_.format == PlyFormat::BinaryBigEndian);
      read_elements(source);
    }
    return finish();
  }

 private:
  void plan() {
    for (std::size_t e = 0; e < header_.elements.size(); ++e) {
      const PlyElement& element = header_.elements[e];
      if (element.name == "vertex") {
        require(vertex_element_ == none, label_ + ": PLY header declares two 'vertex' elements");
        vertex_element_ = e;
      } else if (element.name == "face") {
        require(face_element_ == none, label_ + ": PLY header declares two 'face' elements");
        face_element_ = e;
      }
    }
    require(vertex_element_ != none, label_ + ": PLY header has no 'vertex' element");
    plan_vertices(header_.elements[vertex_element_]);
    if (face_element_ != none) plan_faces(header_.elements[face_element_]);
  }

  void plan_vertices(const PlyElement& vertex) {
    require(vertex.count <= std::numeric_limits<std::uint32_t>::max(),
            label_ + ": header declares " + element_count("vertex", vertex.count) + "; at most " +
                std::to_string(std::numeric_limits<std::uint32_t>::max()) + " are supported");
    bool has_axis[3] = {false, false, false};
    for (const auto& property : vertex.properties) {
      PropertyPlan plan;
      const int axis = property.name == "x" ? 0 : property.name == "y" ? 1 : property.name == "z" ? 2 : -1;
      if (axis >= 0) {
        require(!property.is_list && !detail::is_integer(property.type),
                label_ + ": vertex property '" + property.name + "' is " +
                    (property.is_list ? "a list" : "of type " + ply_type_name(property.type)) +
                    "; x, y and z must be float or double");
        plan = {Role::Coordinate, static_cast<std::size_t>(axis)};
        has_axis[axis] = true;
      } else if (!property.is_list && detail::fits_float_attribute(property.type)) {
        plan = {Role::Attribute, attribute_names_.size()};
        attribute_names_.push_back(property.name);
        attribute_units_.push_back(unit_of(property.name));
      } else {
        skipped_.push_back(property.name);
      }
      vertex_plan_.push_back(plan);
    }
    for (int axis = 0; axis < 3; ++axis)
      require(has_axis[axis], label_ + ": vertex element has no '" + std::string(1, char('x' + axis)) + "' property");
  }

  void plan_faces(const PlyElement& face) {
    bool indices_found = false;
    for (const auto& property : face.properties) {
      PropertyPlan plan;
      if (!indices_found && (property.name == "vertex_indices" || property.name == "vertex_index")) {
        require(property.is_list && detail::is_integer(property.type),
                label_ + ": face property '" + property.name + "' must be a list of integers, but it is " +
                    (property.is_list ? "a list of " + ply_type_name(property.type)
                                      : "a single " + ply_type_name(property.type)));
        plan.role = Role::FaceIndices;
        indices_found = true;
      }
      face_plan_.push_back(plan);
    }
  }

  std::string unit_of(const std::string& name) const {
    for (const auto& [property, unit] : header_.units)
      if (property == name) return unit;
    return {};
  }

  template <class Source>
  void read_elements(Source& source) {
    for (std::size_t e = 0; e < header_.elements.size(); ++e) {
      const PlyElement& element = header_.elements[e];
      if (e == vertex_element_)
        read_vertices(source, element);
      else if (e == face_element_)
        read_faces(source, element);
      else
        source.skip_element(element);
    }
  }

  template <class Source, class Body>
  void for_each_instance(Source& source, const PlyElement& element, Body body) {
    std::uint64_t done = 0;
    try {
      for (; done < element.count; ++done) {
        source.begin(element, done);
        body(done);
        source.end();
      }
    } catch (const DataEnded&) {
      throw Error(label_ + ": header declares " + element_count(element.name, element.count) +
                  " but the data ends after " + std::to_string(done) + " of them");
    }
  }

  template <class Source>
  void read_vertices(Source& source, const PlyElement& vertex) {
    assembly_.emplace(attribute_names_, attribute_units_, false, face_element_ != none);
    if constexpr (std::is_same_v<Source, BinaryData>) {
      if (std::none_of(vertex.properties.begin(), vertex.properties.end(),
                       [](const PlyProperty& property) { return property.is_list; })) {
        read_fixed_size_vertices(source, vertex);
        return;
      }
    }
    assembly_->reserve(static_cast<std::size_t>(std::min(vertex.count, source.max_instances(vertex))));
    std::vector<float> attribute_values(attribute_names_.size());
    for_each_instance(source, vertex, [&](std::uint64_t index) {
      double xyz[3] = {0, 0, 0};
      for (std::size_t p = 0; p < vertex.properties.size(); ++p) {
        const PlyProperty& property = vertex.properties[p];
        const PropertyPlan& plan = vertex_plan_[p];
        switch (plan.role) {
          case Role::Coordinate:
            xyz[plan.slot] = source.value(property);
            break;
          case Role::Attribute:
            attribute_values[plan.slot] = detail::narrow_to_float(source.value(property));
            break;
          default:
            source.skip(property);
            break;
        }
      }
      assembly_->add(detail::narrow_to_float(xyz[0]), detail::narrow_to_float(xyz[1]), detail::narrow_to_float(xyz[2]),
                     attribute_values.data(), static_cast<std::uint32_t>(index));
    });
  }

  // The common case, and the one that must be fast: every vertex has the same size, so the data is one
  // block whose size is checked once and whose properties are decoded column by column.
  void read_fixed_size_vertices(BinaryData& source, const PlyElement& vertex) {
    std::size_t vertex_bytes = 0;
    for (const auto& property : vertex.properties) vertex_bytes += detail::byte_size(property.type);
    const std::uint64_t available = source.instances_available(vertex_bytes);
    if (available < vertex.count)
      throw Error(label_ + ": header declares " + element_count("vertex", vertex.count) + " but the data ends after " +
                  std::to_string(available) + " of them");
    const auto count = static_cast<std::size_t>(vertex.count);
    const unsigned char* block = source.take(count * vertex_bytes);
    assembly_->bulk_begin(count);
    std::vector<Point3f>& points = assembly_->bulk_points();
    std::size_t offset = 0;
    for (std::size_t p = 0; p < vertex.properties.size(); ++p) {
      const PlyProperty& property = vertex.properties[p];
      const PropertyPlan& plan = vertex_plan_[p];
      if (plan.role == Role::Coordinate) {
        float Point3f::*axis = plan.slot == 0 ? &Point3f::x : plan.slot == 1 ? &Point3f::y : &Point3f::z;
        detail::decode_column(property.type, source.big_endian(), block + offset, vertex_bytes, count,
                              [&](std::size_t i, double value) { points[i].*axis = detail::narrow_to_float(value); });
      } else if (plan.role == Role::Attribute) {
        std::vector<float>& values = assembly_->bulk_attribute(plan.slot);
        detail::decode_column(property.type, source.big_endian(), block + offset, vertex_bytes, count,
                              [&](std::size_t i, double value) { values[i] = detail::narrow_to_float(value); });
      }
      offset += detail::byte_size(property.type);
    }
    assembly_->bulk_finish();
  }

  template <class Source>
  void read_faces(Source& source, const PlyElement& face) {
    const std::uint64_t vertex_count = header_.elements[vertex_element_].count;
    // A face has at least 3 corners, which bounds the reservation by the data actually present.
    triangles_.reserve(static_cast<std::size_t>(std::min(face.count, source.max_instances(face, 3))));
    for_each_instance(source, face, [&](std::uint64_t index) {
      for (std::size_t p = 0; p < face.properties.size(); ++p) {
        const PlyProperty& property = face.properties[p];
        if (face_plan_[p].role != Role::FaceIndices) {
          source.skip(property);
          continue;
        }
        const std::uint64_t corners = source.list_count(property);
        if (corners < 3)
          throw Error(source.where() + "face " + std::to_string(index) + " has " + std::to_string(corners) +
                      " vertex indices; a face needs at least 3");
        auto corner = [&](std::uint64_t item) {
          const std::int64_t vertex = source.list_item_integer(property, item);
          if (vertex < 0 || static_cast<std::uint64_t>(vertex) >= vertex_count)
            throw Error(source.where() + "face " + std::to_string(index) + " refers to vertex " +
                        std::to_string(vertex) + ", but the header declares " + element_count("vertex", vertex_count));
          return static_cast<std::uint32_t>(vertex);
        };
        const std::uint32_t first = corner(0);
        std::uint32_t previous = corner(1);
        for (std::uint64_t item = 2; item < corners; ++item) {
          const std::uint32_t next = corner(item);
          triangles_.push_back({first, previous, next});
          previous = next;
        }
      }
    });
  }

  ReadResult finish() {
    ReadResult result;
    result.non_finite_dropped = assembly_->non_finite_dropped();
    result.skipped_properties = std::move(skipped_);
    if (result.non_finite_dropped > 0 && !triangles_.empty()) {
      // Faces are read against the file's vertex numbering; renumber them to the kept points.
      const std::vector<std::uint32_t>& point_of_vertex = assembly_->point_of_source();
      std::size_t kept = 0;
      for (const Triangle& triangle : triangles_) {
        Triangle renumbered;
        bool complete = true;
        for (int corner = 0; corner < 3; ++corner) {
          renumbered[corner] = point_of_vertex[triangle[corner]];
          complete = complete && renumbered[corner] != detail::CloudAssembly::dropped;
        }
        if (complete) triangles_[kept++] = renumbered;
      }
      triangles_.resize(kept);
    }
    result.triangles = std::move(triangles_);
    result.cloud = std::move(assembly_->cloud());
    return result;
  }

  static constexpr std::size_t none = std::numeric_limits<std::size_t>::max();

  const std::string& label_;
  const PlyHeader& header_;
  std::size_t vertex_element_ = none;
  std::size_t face_element_ = none;
  std::vector<PropertyPlan> vertex_plan_;
  std::vector<PropertyPlan> face_plan_;
  std::vector<std::string> attribute_names_;
  std::vector<std::string> attribute_units_;
  std::vector<std::string> skipped_;
  std::optional<detail::CloudAssembly> assembly_;
  std::vector<Triangle> triangles_;
};

void append_header_line(std::string& out, const std::string& line) {
  out += line;
  out += '\n';
}

std::string ply_bytes(const PointCloud& cloud, const std::vector<Triangle>& triangles, PlyFormat format) {
  std::string out;
  append_header_line(out, "ply");
  append_header_line(out, format == PlyFormat::Ascii                ? "format ascii 1.0"
                          : format == PlyFormat::BinaryLittleEndian ? "format binary_little_endian 1.0"
                                                                    : "format binary_big_endian 1.0");
  append_header_line(out, "comment written by deflash");
  for (const auto& attribute : cloud.attributes)
    if (!attribute.unit.empty()) append_header_line(out, "comment unit " + attribute.name + " " + attribute.unit);
  append_header_line(out, "element vertex " + std::to_string(cloud.size()));
  append_header_line(out, "property float x");
  append_header_line(out, "property float y");
  append_header_line(out, "property float z");
  for (const auto& attribute : cloud.attributes) append_header_line(out, "property float " + attribute.name);
  if (!triangles.empty()) {
    append_header_line(out, "element face " + std::to_string(triangles.size()));
    append_header_line(out, "property list uchar uint vertex_indices");
  }
  append_header_line(out, "end_header");

  if (format == PlyFormat::Ascii) {
    out.reserve(out.size() + cloud.size() * (3 + cloud.attributes.size()) * 12 + triangles.size() * 32);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const Point3f& p = cloud.points[i];
      detail::append_float(out, p.x);
      out += ' ';
      detail::append_float(out, p.y);
      out += ' ';
      detail::append_float(out, p.z);
      for (const auto& attribute : cloud.attributes) {
        out += ' ';
        detail::append_float(out, attribute.values[i]);
      }
      out += '\n';
    }
    for (const Triangle& triangle : triangles)
      out += "3 " + std::to_string(triangle[0]) + " " + std::to_string(triangle[1]) + " " +
             std::to_string(triangle[2]) + "\n";
    return out;
  }

  const bool big_endian = format == PlyFormat::BinaryBigEndian;
  const std::size_t vertex_bytes = 4 * (3 + cloud.attributes.size());
  const std::size_t data_start = out.size();
  out.resize(data_start + cloud.size() * vertex_bytes + triangles.size() * 13);
  auto* p = reinterpret_cast<unsigned char*>(out.data() + data_start);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    detail::store_float(p, cloud.points[i].x, big_endian);
    detail::store_float(p + 4, cloud.points[i].y, big_endian);
    detail::store_float(p + 8, cloud.points[i].z, big_endian);
    p += 12;
    for (const auto& attribute : cloud.attributes) {
      detail::store_float(p, attribute.values[i], big_endian);
      p += 4;
    }
  }
  for (const Triangle& triangle : triangles) {
    *p++ = 3;
    for (std::uint32_t vertex : triangle) {
      detail::store_u32(p, vertex, big_endian);
      p += 4;
    }
  }
  return out;
}

}  // namespace

ReadResult read_ply(const std::filesystem::path& path) {
  const std::string label = detail::file_label(path);
  const std::string bytes = detail::read_file_bytes(path);
  const PlyHeader header = parse_header(label, bytes);
  return PlyReader(label, header).read(std::string_view(bytes).substr(header.data_offset));
}

void write_ply(const PointCloud& cloud, const std::filesystem::path& path, PlyFormat format) {
  write_ply(cloud, {}, path, format);
}

void write_ply(const PointCloud& cloud, const std::vector<Triangle>& triangles, const std::filesystem::path& path,
               PlyFormat format) {
  const std::string label = detail::file_label(path);
  detail::check_attributes_writable(cloud, label, "PLY", {});
  for (std::size_t t = 0; t < triangles.size(); ++t)
    for (std::uint32_t vertex : triangles[t])
      require(vertex < cloud.size(), label + ": triangle " + std::to_string(t) + " refers to point " +
                                         std::to_string(vertex) + ", but the cloud has " +
                                         std::to_string(cloud.size()) + " points");
  detail::write_file_atomically(path, ply_bytes(cloud, triangles, format));
}

}  // namespace deflash::io
