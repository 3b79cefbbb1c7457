// PCD (the Point Cloud Library's format), versions 0.5 to 0.7: DATA ascii, binary and binary_compressed.
#include <lzf.h>

#include <algorithm>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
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

enum class Role : std::uint8_t { Coordinate, Attribute, Skip };

struct PcdField {
  std::string name;
  char type = 'F';        // 'I', 'U' or 'F'
  std::size_t size = 0;   // bytes of one value
  std::size_t count = 1;  // values per point
  ScalarType scalar = ScalarType::Float32;
  std::size_t offset = 0;  // of the field in a point record
  Role role = Role::Skip;
  std::size_t slot = 0;  // axis of a coordinate, index of an attribute
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0;
  std::uint64_t height = 0;
  std::uint64_t points = 0;
  PcdFormat data = PcdFormat::Ascii;
  std::size_t data_offset = 0;
  std::size_t data_first_line = 0;
  std::size_t point_bytes = 0;
  std::vector<std::pair<std::string, std::string>> units;  // field name, unit
  std::vector<std::string> attribute_names;                // fields kept, in slot order
  std::vector<std::string> skipped;                        // fields not kept, padding aside
};

// Beyond this a point record is not a point cloud; the limit keeps size arithmetic far from overflow.
constexpr std::size_t largest_point_bytes = std::size_t(1) << 30;

// LZF expands at most 264 bytes from a 3-byte back reference, so no valid block exceeds 88 times its
// compressed size; a larger claim is a lie and must not drive an allocation.
constexpr std::uint64_t lzf_max_expansion = 90;

bool scalar_type_of(char type, std::size_t size, ScalarType& scalar) {
  switch (type) {
    case 'F':
      if (size == 4)
        scalar = ScalarType::Float32;
      else if (size == 8)
        scalar = ScalarType::Float64;
      else
        return false;
      return true;
    case 'I':
    case 'U': {
      const bool is_signed = type == 'I';
      if (size == 1)
        scalar = is_signed ? ScalarType::Int8 : ScalarType::UInt8;
      else if (size == 2)
        scalar = is_signed ? ScalarType::Int16 : ScalarType::UInt16;
      else if (size == 4)
        scalar = is_signed ? ScalarType::Int32 : ScalarType::UInt32;
      else if (size == 8)
        scalar = is_signed ? ScalarType::Int64 : ScalarType::UInt64;
      else
        return false;
      return true;
    }
    default:
      return false;
  }
}

std::string describe(const PcdField& field) {
  return "TYPE " + std::string(1, field.type) + " SIZE " + std::to_string(field.size) + " COUNT " +
         std::to_string(field.count);
}

class PcdHeaderParser {
 public:
  PcdHeaderParser(const std::string& label, std::string_view bytes) : label_(label), bytes_(bytes) {}

  PcdHeader parse() {
    if (bytes_.empty()) throw Error(label_ + ": not a PCD file (the file is empty)");
    detail::LineCursor lines(bytes_, 1);
    std::string_view line;
    bool data_seen = false;
    while (!data_seen && lines.next_line(line)) {
      at_ = label_ + ": line " + std::to_string(lines.line_number()) + ": ";
      detail::WordCursor words(line);
      std::string_view keyword;
      if (!words.next(keyword)) continue;
      if (keyword.front() == '#') {
        read_comment(keyword, words);
        continue;
      }
      const std::vector<std::string_view> values = detail::split_words(words.rest());
      if (keyword == "VERSION") {
        read_version(values);
      } else if (keyword == "FIELDS" || keyword == "COLUMNS") {  // COLUMNS: PCD 0.5
        names_ = values;
      } else if (keyword == "SIZE") {
        sizes_ = values;
      } else if (keyword == "TYPE") {
        types_ = values;
      } else if (keyword == "COUNT") {
        counts_ = values;
      } else if (keyword == "WIDTH") {
        width_ = count_value(keyword, values);
      } else if (keyword == "HEIGHT") {
        height_ = count_value(keyword, values);
      } else if (keyword == "POINTS") {
        points_ = count_value(keyword, values);
      } else if (keyword == "VIEWPOINT") {
        read_viewpoint(values);
      } else if (keyword == "DATA") {
        read_data_kind(values);
        data_seen = true;
      } else {
        if (!keyword_seen_)
          throw Error(label_ + ": not a PCD file (line " + std::to_string(lines.line_number()) + ", '" +
                      detail::excerpt(line) + "', is not a PCD header line)");
        throw Error(at_ + "unknown PCD header keyword '" + detail::excerpt(keyword) + "'");
      }
      keyword_seen_ = true;
    }
    if (!data_seen) {
      if (!keyword_seen_) throw Error(label_ + ": not a PCD file (no header keywords)");
      throw Error(label_ + ": PCD header has no DATA line");
    }
    header_.data_offset = lines.offset();
    header_.data_first_line = lines.line_number() + 1;
    build_fields();
    build_dimensions();
    return std::move(header_);
  }

 private:
  void read_comment(std::string_view keyword, detail::WordCursor& words) {
    // Our unit convention: "# unit NAME UNIT..."
    std::string_view word, name;
    if (keyword == "#" && words.next(word) && word == "unit" && words.next(name) && !words.rest().empty())
      header_.units.emplace_back(std::string(name), std::string(words.rest()));
  }

  void read_version(const std::vector<std::string_view>& values) {
    static constexpr std::string_view known[] = {"0.7", ".7", "0.6", ".6", "0.5", ".5"};
    require(values.size() == 1 && std::find(std::begin(known), std::end(known), values[0]) != std::end(known),
            at_ + "unsupported PCD VERSION '" + detail::excerpt(values.empty() ? "" : values[0]) +
                "' (expected 0.5, 0.6 or 0.7)");
    pre_0_7_ = values[0] != "0.7" && values[0] != ".7";
  }

  std::uint64_t count_value(std::string_view keyword, const std::vector<std::string_view>& values) {
    std::uint64_t value = 0;
    require(values.size() == 1 && detail::parse_unsigned(values[0], value) == ParsedNumber::Ok,
            at_ + std::string(keyword) + " '" + detail::excerpt(values.empty() ? "" : values[0]) +
                "' is not a non-negative integer");
    return value;
  }

  void read_viewpoint(const std::vector<std::string_view>& values) {
    // Parsed only to reject a malformed header: a reader of scans has no use for the sensor pose here.
    require(values.size() == 7,
            at_ + "VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz), found " + std::to_string(values.size()));
    for (const auto& value : values) {
      double number = 0;
      require(detail::parse_number(value, ScalarType::Float64, number) == ParsedNumber::Ok,
              at_ + "VIEWPOINT value '" + detail::excerpt(value) + "' is not a number");
    }
  }

  void read_data_kind(const std::vector<std::string_view>& values) {
    const std::string_view kind = values.size() == 1 ? values[0] : std::string_view();
    if (kind == "ascii")
      header_.data = PcdFormat::Ascii;
    else if (kind == "binary")
      header_.data = PcdFormat::Binary;
    else if (kind == "binary_compressed")
      header_.data = PcdFormat::BinaryCompressed;
    else
      throw Error(at_ + "unknown DATA '" + detail::excerpt(kind) + "' (expected ascii, binary or binary_compressed)");
  }

  void build_fields() {
    require(!names_.empty(), label_ + ": PCD header has no FIELDS line");
    const std::size_t n = names_.size();
    auto check_entries = [&](const std::vector<std::string_view>& entries, const char* keyword) {
      require(entries.size() == n, label_ + ": " + keyword + " has " + std::to_string(entries.size()) +
                                       " entries for " + std::to_string(n) + " FIELDS");
    };
    require(!sizes_.empty(), label_ + ": PCD header has no SIZE line");
    check_entries(sizes_, "SIZE");
    // Before 0.7 TYPE and COUNT were optional: every field was a single float.
    require(!types_.empty() || pre_0_7_, label_ + ": PCD header has no TYPE line");
    if (!types_.empty()) check_entries(types_, "TYPE");
    if (!counts_.empty()) check_entries(counts_, "COUNT");

    bool axis_found[3] = {false, false, false};
    std::unordered_set<std::string> names_seen;  // a header may list millions of fields
    std::size_t offset = 0;
    for (std::size_t i = 0; i < n; ++i) {
      PcdField field;
      field.name = std::string(names_[i]);
      const std::string_view type = types_.empty() ? std::string_view("F") : types_[i];
      require(type.size() == 1 && (type[0] == 'F' || type[0] == 'I' || type[0] == 'U'),
              label_ + ": unknown TYPE '" + detail::excerpt(type) + "' for field '" + field.name + "'");
      field.type = type[0];
      std::uint64_t size = 0, count = 1;
      require(detail::parse_unsigned(sizes_[i], size) == ParsedNumber::Ok,
              label_ + ": SIZE '" + detail::excerpt(sizes_[i]) + "' of field '" + field.name + "' is not a number");
      field.size = static_cast<std::size_t>(std::min<std::uint64_t>(size, largest_point_bytes));
      require(scalar_type_of(field.type, field.size, field.scalar),
              label_ + ": unsupported SIZE " + std::to_string(size) + " for TYPE " + std::string(1, field.type) +
                  " field '" + field.name + "' (" + (field.type == 'F' ? "4 or 8" : "1, 2, 4 or 8") + " expected)");
      if (!counts_.empty())
        require(detail::parse_unsigned(counts_[i], count) == ParsedNumber::Ok && count >= 1,
                label_ + ": COUNT '" + detail::excerpt(counts_[i]) + "' of field '" + field.name +
                    "' is not a positive integer");
      require(count <= largest_point_bytes / field.size && offset + count * field.size <= largest_point_bytes,
              label_ + ": fields add up to more than " + std::to_string(largest_point_bytes) + " bytes per point");
      field.count = static_cast<std::size_t>(count);
      field.offset = offset;
      offset += field.size * field.count;

      require(field.name == "_" || names_seen.insert(field.name).second,
              label_ + ": field '" + field.name + "' appears twice in FIELDS");
      plan(field, axis_found);
      header_.fields.push_back(std::move(field));
    }
    header_.point_bytes = offset;
    for (int axis = 0; axis < 3; ++axis)
      require(axis_found[axis], label_ + ": no field '" + std::string(1, char('x' + axis)) + "' (FIELDS " +
                                    detail::excerpt(join(names_)) + ")");
  }

  void plan(PcdField& field, bool axis_found[3]) {
    const int axis = field.name == "x" ? 0 : field.name == "y" ? 1 : field.name == "z" ? 2 : -1;
    if (axis >= 0) {
      require(
          field.type == 'F' && field.count == 1,
          label_ + ": field '" + field.name + "' must be TYPE F, SIZE 4 or 8, COUNT 1 (found " + describe(field) + ")");
      field.role = Role::Coordinate;
      field.slot = static_cast<std::size_t>(axis);
      axis_found[axis] = true;
    } else if (field.name == "_") {
      field.role = Role::Skip;  // padding PCL inserts for alignment
    } else if (field.count == 1 && detail::fits_float_attribute(field.scalar) && field.name != "rgb" &&
               field.name != "rgba") {
      field.role = Role::Attribute;
      field.slot = header_.attribute_names.size();
      header_.attribute_names.push_back(field.name);
    } else {
      field.role = Role::Skip;
      header_.skipped.push_back(field.name);
    }
  }

  void build_dimensions() {
    require(width_ || points_, label_ + ": PCD header has neither WIDTH nor POINTS");
    // PCD 0.5 files may give only POINTS: an unordered cloud.
    header_.width = width_ ? *width_ : *points_;
    header_.height = height_ ? *height_ : 1;
    require(header_.height == 0 || header_.width <= std::numeric_limits<std::uint64_t>::max() / header_.height,
            label_ + ": WIDTH " + std::to_string(header_.width) + " x HEIGHT " + std::to_string(header_.height) +
                " is too large");
    const std::uint64_t cells = header_.width * header_.height;
    header_.points = points_ ? *points_ : cells;
    require(header_.points == cells, label_ + ": POINTS " + std::to_string(header_.points) +
                                         " does not equal WIDTH x HEIGHT = " + std::to_string(header_.width) + " x " +
                                         std::to_string(header_.height) + " = " + std::to_string(cells));
    if (header_.height > 1)
      require(cells <= std::numeric_limits<std::uint32_t>::max(),
              label_ + ": organized cloud of " + std::to_string(cells) + " cells is larger than a Grid can index");
  }

  static std::string join(const std::vector<std::string_view>& words) {
    std::string joined;
    for (const auto& word : words) joined += (joined.empty() ? "" : " ") + std::string(word);
    return joined;
  }

 private:
  const std::string& label_;
  std::string_view bytes_;
  std::string at_;
  PcdHeader header_;
  bool keyword_seen_ = false;
  bool pre_0_7_ = false;
  std::vector<std::string_view> names_, sizes_, types_, counts_;
  std::optional<std::uint64_t> width_, height_, points_;
};

class PcdReader {
 public:
  PcdReader(const std::string& label, const PcdHeader& header) : label_(label), header_(header) {
    for (const PcdField& field : header.fields)
      if (field.role != Role::Skip) used_.push_back(&field);
    std::vector<std::string> units;
    for (const auto& name : header.attribute_names) units.push_back(unit_of(name));
    assembly_.emplace(header.attribute_names, units, header.height > 1, false);
    attribute_values_.resize(header.attribute_names.size());
  }

  void read(std::string_view bytes) {
    const std::string_view data = bytes.substr(header_.data_offset);
    switch (header_.data) {
      case PcdFormat::Ascii:
        read_ascii(data);
        break;
      case PcdFormat::Binary:
        read_binary(data);
        break;
      case PcdFormat::BinaryCompressed:
        read_compressed(data);
        break;
    }
  }

  detail::CloudAssembly& assembly() { return *assembly_; }

 private:
  std::string unit_of(const std::string& name) const {
    for (const auto& [field, unit] : header_.units)
      if (field == name) return unit;
    return {};
  }

  [[noreturn]] void data_ended(std::uint64_t complete) const {
    throw Error(label_ + ": header declares " + std::to_string(header_.points) + " points but the data ends after " +
                std::to_string(complete) + " of them");
  }

  void reserve(std::uint64_t possible) {
    assembly_->reserve(static_cast<std::size_t>(std::min(header_.points, possible)));
  }

  void add_point(const double (&xyz)[3], std::uint64_t index) {
    // Cell indices fit: an organized cloud has at most UINT32_MAX cells (checked with the header).
    assembly_->add(detail::narrow_to_float(xyz[0]), detail::narrow_to_float(xyz[1]), detail::narrow_to_float(xyz[2]),
                   attribute_values_.data(), static_cast<std::uint32_t>(index));
  }

  // Binary layouts differ only in where a value lives: record-major (binary) or field-major
  // (binary_compressed, which PCL lays out so each field compresses well). Either way the point count
  // is checked against the data, so the fields are decoded column by column straight into the cloud.
  void decode(const unsigned char* data, bool field_major) {
    const auto count = static_cast<std::size_t>(header_.points);
    assembly_->bulk_begin(count);
    std::vector<Point3f>& points = assembly_->bulk_points();
    for (const PcdField* field : used_) {
      const unsigned char* first = data + (field_major ? count * field->offset : field->offset);
      const std::size_t stride = field_major ? field->size : header_.point_bytes;
      if (field->role == Role::Coordinate) {
        float Point3f::*axis = field->slot == 0 ? &Point3f::x : field->slot == 1 ? &Point3f::y : &Point3f::z;
        detail::decode_column(field->scalar, false, first, stride, count,
                              [&](std::size_t i, double value) { points[i].*axis = detail::narrow_to_float(value); });
      } else {
        std::vector<float>& values = assembly_->bulk_attribute(field->slot);
        detail::decode_column(field->scalar, false, first, stride, count,
                              [&](std::size_t i, double value) { values[i] = detail::narrow_to_float(value); });
      }
    }
    assembly_->bulk_finish();
  }

  void read_binary(std::string_view data) {
    const std::uint64_t available = data.size() / header_.point_bytes;
    if (available < header_.points) data_ended(available);
    decode(reinterpret_cast<const unsigned char*>(data.data()), false);
  }

  void read_compressed(std::string_view data) {
    const std::string inconsistent = label_ + ": binary_compressed sizes inconsistent: ";
    if (data.size() < 8) throw Error(inconsistent + "the data ends before the compressed and uncompressed sizes");
    const auto* sizes = reinterpret_cast<const unsigned char*>(data.data());
    const std::uint32_t compressed = detail::load_u32(sizes, false);
    const std::uint32_t uncompressed = detail::load_u32(sizes + 4, false);
    const std::uint64_t needed = header_.points <= std::numeric_limits<std::uint32_t>::max() / header_.point_bytes
                                     ? header_.points * header_.point_bytes
                                     : std::numeric_limits<std::uint64_t>::max();
    require(uncompressed == needed,
            inconsistent + "the block holds " + std::to_string(uncompressed) + " bytes uncompressed, but " +
                std::to_string(header_.points) + " points of " + std::to_string(header_.point_bytes) + " bytes need " +
                (needed == std::numeric_limits<std::uint64_t>::max() ? std::string("more than 4 GiB")
                                                                     : std::to_string(needed)));
    require(compressed <= data.size() - 8, inconsistent + "the block claims " + std::to_string(compressed) +
                                               " compressed bytes, but only " + std::to_string(data.size() - 8) +
                                               " follow the header");
    require(uncompressed <= std::uint64_t(compressed) * lzf_max_expansion, inconsistent + std::to_string(compressed) +
                                                                               " compressed bytes cannot expand to " +
                                                                               std::to_string(uncompressed));
    if (uncompressed == 0) return;
    std::vector<unsigned char> fields(uncompressed);
    const unsigned int produced = lzf_decompress(data.data() + 8, compressed, fields.data(), uncompressed);
    require(produced == uncompressed, label_ + ": binary_compressed data is corrupt (LZF decompression " +
                                          (produced == 0 ? std::string("failed")
                                                         : "gave " + std::to_string(produced) + " of " +
                                                               std::to_string(uncompressed) + " bytes") +
                                          ")");
    decode(fields.data(), true);
  }

  void read_ascii(std::string_view text) {
    detail::LineCursor lines(text, header_.data_first_line);
    std::size_t values_per_point = 0;
    for (const PcdField& field : header_.fields) values_per_point += field.count;
    reserve(text.size() / (2 * values_per_point) + 1);
    std::string_view line, word;
    for (std::uint64_t i = 0; i < header_.points; ++i) {
      if (!lines.next_nonblank_line(line)) data_ended(i);
      auto where = [&] { return label_ + ": line " + std::to_string(lines.line_number()) + ": "; };
      detail::WordCursor words(line);
      std::size_t taken = 0;
      double xyz[3] = {0, 0, 0};
      for (const PcdField& field : header_.fields) {
        for (std::size_t c = 0; c < field.count; ++c, ++taken) {
          if (!words.next(word))
            throw Error(where() + "point " + std::to_string(i) + " has " + std::to_string(taken) +
                        " values, but FIELDS, COUNT declare " + std::to_string(values_per_point));
          if (field.role == Role::Skip) continue;
          double value = 0;
          const ParsedNumber parsed = detail::parse_number(word, field.scalar, value);
          if (parsed != ParsedNumber::Ok)
            throw Error(where() + "'" + detail::excerpt(word) + "' is " +
                        (parsed == ParsedNumber::OutOfRange
                             ? "out of range for " + describe(field)
                             : std::string(detail::is_integer(field.scalar) ? "not an integer" : "not a number")) +
                        " (field " + field.name + " of point " + std::to_string(i) + ")");
          if (field.role == Role::Coordinate)
            xyz[field.slot] = value;
          else
            attribute_values_[field.slot] = detail::narrow_to_float(value);
        }
      }
      if (words.next(word))
        throw Error(where() + "point " + std::to_string(i) + " has more than the " + std::to_string(values_per_point) +
                    " values FIELDS, COUNT declare");
      add_point(xyz, i);
    }
  }

  const std::string& label_;
  const PcdHeader& header_;
  std::vector<const PcdField*> used_;
  std::optional<detail::CloudAssembly> assembly_;
  std::vector<float> attribute_values_;
};

void append_line(std::string& out, const std::string& line) {
  out += line;
  out += '\n';
}

std::string pcd_bytes(const PointCloud& cloud, PcdFormat format, const std::string& label) {
  const bool organized = cloud.organized();
  const std::uint64_t width = organized ? cloud.grid.width : cloud.size();
  const std::uint64_t height = organized ? cloud.grid.height : 1;
  const std::size_t cells = static_cast<std::size_t>(width * height);
  const std::size_t fields = 3 + cloud.attributes.size();

  std::string out;
  append_line(out, "# .PCD v0.7 - Point Cloud Data file format, written by deflash");
  for (const auto& attribute : cloud.attributes)
    if (!attribute.unit.empty()) append_line(out, "# unit " + attribute.name + " " + attribute.unit);
  std::string names = "FIELDS x y z", sizes = "SIZE 4 4 4", types = "TYPE F F F", counts = "COUNT 1 1 1";
  for (const auto& attribute : cloud.attributes) {
    names += " " + attribute.name;
    sizes += " 4";
    types += " F";
    counts += " 1";
  }
  append_line(out, "VERSION 0.7");
  append_line(out, names);
  append_line(out, sizes);
  append_line(out, types);
  append_line(out, counts);
  append_line(out, "WIDTH " + std::to_string(width));
  append_line(out, "HEIGHT " + std::to_string(height));
  append_line(out, "VIEWPOINT 0 0 0 1 0 0 0");
  append_line(out, "POINTS " + std::to_string(cells));
  append_line(out, format == PcdFormat::Ascii    ? "DATA ascii"
                   : format == PcdFormat::Binary ? "DATA binary"
                                                 : "DATA binary_compressed");

  // Cell c holds point point_of_cell[c], or nothing (kNoPoint): the PCD convention stores NaN there.
  const std::vector<std::int32_t> point_of_cell = organized ? point_index_by_cell(cloud) : std::vector<std::int32_t>();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto value = [&](std::size_t cell, std::size_t field) {
    if (organized && point_of_cell[cell] == kNoPoint) return nan;
    const std::size_t point = organized ? std::size_t(point_of_cell[cell]) : cell;
    if (field < 3) {
      const Point3f& p = cloud.points[point];
      return field == 0 ? p.x : field == 1 ? p.y : p.z;
    }
    return cloud.attributes[field - 3].values[point];
  };

  if (format == PcdFormat::Ascii) {
    out.reserve(out.size() + cells * fields * 12);
    for (std::size_t cell = 0; cell < cells; ++cell) {
      for (std::size_t field = 0; field < fields; ++field) {
        if (field > 0) out += ' ';
        detail::append_float(out, value(cell, field));
      }
      out += '\n';
    }
    return out;
  }

  std::string values(cells * fields * 4, '\0');
  auto* p = reinterpret_cast<unsigned char*>(values.data());
  for (std::size_t cell = 0; cell < cells; ++cell)
    for (std::size_t field = 0; field < fields; ++field) {
      // binary: one record per point; binary_compressed: one run of values per field.
      const std::size_t at = format == PcdFormat::Binary ? (cell * fields + field) * 4 : (field * cells + cell) * 4;
      detail::store_float(p + at, value(cell, field), false);
    }
  if (format == PcdFormat::Binary) return out + values;

  require(values.size() <= std::numeric_limits<std::uint32_t>::max(),
          label + ": PCD binary_compressed cannot hold more than 4 GiB of point data");
  // LZF output never exceeds 104% of its input; the slack covers tiny inputs.
  std::string compressed(values.size() + values.size() / 16 + 64, '\0');
  unsigned int compressed_size = 0;
  if (!values.empty()) {
    compressed_size = lzf_compress(values.data(), static_cast<unsigned int>(values.size()), compressed.data(),
                                   static_cast<unsigned int>(compressed.size()));
    require(compressed_size != 0, label + ": LZF compression failed");
  }
  unsigned char size_words[8];
  detail::store_u32(size_words, compressed_size, false);
  detail::store_u32(size_words + 4, static_cast<std::uint32_t>(values.size()), false);
  out.append(reinterpret_cast<const char*>(size_words), 8);
  out.append(compressed.data(), compressed_size);
  return out;
}

}  // namespace

ReadResult read_pcd(const std::filesystem::path& path) {
  const std::string label = detail::file_label(path);
  const std::string bytes = detail::read_file_bytes(path);
  const PcdHeader header = PcdHeaderParser(label, bytes).parse();
  PcdReader reader(label, header);
  reader.read(bytes);

  ReadResult result;
  result.non_finite_dropped = reader.assembly().non_finite_dropped();
  result.skipped_properties = header.skipped;
  result.cloud = std::move(reader.assembly().cloud());
  if (header.height > 1) {
    result.cloud.grid.width = static_cast<std::uint32_t>(header.width);
    result.cloud.grid.height = static_cast<std::uint32_t>(header.height);
  }
  return result;
}

void write_pcd(const PointCloud& cloud, const std::filesystem::path& path, PcdFormat format) {
  const std::string label = detail::file_label(path);
  detail::check_attributes_writable(cloud, label, "PCD", {"rgb", "rgba", "_"});
  detail::write_file_atomically(path, pcd_bytes(cloud, format, label));
}

}  // namespace deflash::io
