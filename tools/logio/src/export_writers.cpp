// SPDX-License-Identifier: MIT
#include "lucid/tools/export_writers.hpp"

#include <matio.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <regex>

#include "lucid/common/file_io.hpp"
#include "lucid/config/config.hpp"
#include "lucid/tools/decoded_log.hpp"

namespace lucid::tools {

namespace {

std::string sanitize(const std::string& s) {
  std::string out;
  for (const char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_') ? c : '_';
  if (out.empty() || std::isdigit(static_cast<unsigned char>(out[0])) != 0) out = "c_" + out;
  return out;
}

std::string csv_quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string number(const LcmFieldValue& v, std::size_t i) {
  char buf[40];
  if (!v.real.empty()) {
    std::snprintf(buf, sizeof buf, "%.17g", v.real[i]);
  } else {
    std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(v.integer[i]));
  }
  return buf;
}

// --- CSV ---------------------------------------------------------------------------------------

class CsvFiles {
 public:
  explicit CsvFiles(std::string dir) : dir_(std::move(dir)) {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    if (ec) throw IoError(dir_, ec.value(), "create directory");
  }
  CsvFiles(const CsvFiles&) = delete;
  CsvFiles& operator=(const CsvFiles&) = delete;
  ~CsvFiles() = default;

  void add(const DecodedEvent& e) {
    std::unique_ptr<FileWriter>& f = files_[e.event.channel];
    if (f == nullptr) {
      const std::string path = dir_ + "/" + sanitize(e.event.channel) + ".csv";
      f = std::make_unique<FileWriter>(path);
      paths_.push_back(path);
      std::string header = "log_utime_us";
      for (const auto& field : e.type->fields) {
        const std::size_t n = field.fixed_size() ? field.fixed_elements() : 1;
        if (field.dims.empty() || !field.fixed_size()) {
          header += "," + field.name;
        } else {
          for (std::size_t i = 0; i < n; ++i) header += "," + field.name + "[" + std::to_string(i) + "]";
        }
      }
      f->write(header + "\n");
    }
    std::string row = std::to_string(e.event.timestamp_us);
    for (std::size_t fi = 0; fi < e.type->fields.size(); ++fi) {
      const LcmField& field = e.type->fields[fi];
      const LcmFieldValue& v = e.message[fi];
      if (value_kind(field.type) == LcmValueKind::kText || !field.fixed_size()) {
        std::string cell;
        for (std::size_t i = 0; i < v.size(); ++i) {
          if (i > 0) cell += ';';
          cell += v.text.empty() ? number(v, i) : v.text[i];
        }
        row += "," + (value_kind(field.type) == LcmValueKind::kText || !field.dims.empty() ? csv_quote(cell) : cell);
      } else {
        for (std::size_t i = 0; i < v.size(); ++i) row += "," + number(v, i);
      }
    }
    row += '\n';
    f->write(row);
  }
  /// Closes every file: throws IoError for the first that could not be written completely.
  void close() {
    for (auto& [name, f] : files_) f->close();
  }
  [[nodiscard]] const std::vector<std::string>& paths() const { return paths_; }

 private:
  std::string dir_;
  std::map<std::string, std::unique_ptr<FileWriter>> files_;
  std::vector<std::string> paths_;
};

// --- MAT ---------------------------------------------------------------------------------------

struct MatColumn {
  const LcmField* field = nullptr;
  std::vector<double> real;         ///< fixed-size real: rows x n, row-major
  std::vector<int64_t> integer;     ///< fixed-size integer
  std::vector<LcmFieldValue> cell;  ///< strings and variable-length arrays
};

struct MatChannel {
  const LcmStruct* type = nullptr;
  std::vector<int64_t> log_utime;
  std::vector<MatColumn> columns;
};

matio_classes mat_class(LcmPrimitive p) {
  switch (p) {
    case LcmPrimitive::kDouble:
      return MAT_C_DOUBLE;
    case LcmPrimitive::kFloat:
      return MAT_C_SINGLE;
    case LcmPrimitive::kInt8:
      return MAT_C_INT8;
    case LcmPrimitive::kInt16:
      return MAT_C_INT16;
    case LcmPrimitive::kInt32:
      return MAT_C_INT32;
    case LcmPrimitive::kByte:
    case LcmPrimitive::kBoolean:
      return MAT_C_UINT8;
    default:
      return MAT_C_INT64;
  }
}

matio_types mat_type(matio_classes c) {
  switch (c) {
    case MAT_C_DOUBLE:
      return MAT_T_DOUBLE;
    case MAT_C_SINGLE:
      return MAT_T_SINGLE;
    case MAT_C_INT8:
      return MAT_T_INT8;
    case MAT_C_INT16:
      return MAT_T_INT16;
    case MAT_C_INT32:
      return MAT_T_INT32;
    case MAT_C_UINT8:
      return MAT_T_UINT8;
    default:
      return MAT_T_INT64;
  }
}

/// Column-major rows x cols data of class `c` from row-major doubles or integers.
std::vector<uint8_t> column_major(matio_classes c, const std::vector<double>& real, const std::vector<int64_t>& integer,
                                  std::size_t rows, std::size_t cols) {
  const std::size_t bytes = c == MAT_C_DOUBLE || c == MAT_C_INT64   ? 8
                            : c == MAT_C_SINGLE || c == MAT_C_INT32 ? 4
                            : c == MAT_C_INT16                      ? 2
                                                                    : 1;
  std::vector<uint8_t> out(rows * cols * bytes);
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t k = 0; k < cols; ++k) {
      const std::size_t src = r * cols + k;
      uint8_t* dst = out.data() + (k * rows + r) * bytes;
      switch (c) {
        case MAT_C_DOUBLE:
          std::memcpy(dst, &real[src], 8);
          break;
        case MAT_C_SINGLE: {
          const auto f = static_cast<float>(real[src]);
          std::memcpy(dst, &f, 4);
          break;
        }
        case MAT_C_INT64:
          std::memcpy(dst, &integer[src], 8);
          break;
        case MAT_C_INT32: {
          const auto v = static_cast<int32_t>(integer[src]);
          std::memcpy(dst, &v, 4);
          break;
        }
        case MAT_C_INT16: {
          const auto v = static_cast<int16_t>(integer[src]);
          std::memcpy(dst, &v, 2);
          break;
        }
        case MAT_C_INT8: {
          const auto v = static_cast<int8_t>(integer[src]);
          std::memcpy(dst, &v, 1);
          break;
        }
        default:
          *dst = static_cast<uint8_t>(integer[src]);
          break;
      }
    }
  }
  return out;
}

/// libmatio reports success even when its writes fail (a full disk gives a cut file and rc 0),
/// so the MAT file is written to a private temporary file, read back (every variable must be
/// there), and only then copied to `path` through the checked FileWriter.
class MatFile {
 public:
  explicit MatFile(const std::string& path) : path_(path) {
    std::string pattern = (std::filesystem::temp_directory_path() / "lucid-export-XXXXXX").string();
    const int fd = mkstemp(pattern.data());
    if (fd < 0) throw IoError(pattern, errno, "create a temporary MATLAB file");
    ::close(fd);
    tmp_ = pattern;
    mat_ = Mat_CreateVer(tmp_.c_str(), "lucid export", MAT_FT_MAT5);
    if (mat_ == nullptr) {
      std::remove(tmp_.c_str());
      throw ConfigError("export: libmatio cannot create a MATLAB file in '" + tmp_ + "'");
    }
  }
  MatFile(const MatFile&) = delete;
  MatFile& operator=(const MatFile&) = delete;
  ~MatFile() {
    if (mat_ != nullptr) Mat_Close(mat_);
    std::remove(tmp_.c_str());
  }
  /// Closes the temporary file, checks it, copies it to the output path.
  void finish() {
    const int rc = Mat_Close(mat_);
    mat_ = nullptr;
    if (rc != 0) throw IoError(tmp_, EIO, "libmatio could not close the MATLAB file");
    verify();
    std::FILE* in = std::fopen(tmp_.c_str(), "rb");
    if (in == nullptr) throw IoError(tmp_, errno, "read back");
    FileWriter out(path_);
    std::vector<char> buffer(1U << 16U);
    std::size_t n = 0;
    while ((n = std::fread(buffer.data(), 1, buffer.size(), in)) > 0) out.write(buffer.data(), n);
    const bool read_ok = std::ferror(in) == 0;
    std::fclose(in);
    if (!read_ok) throw IoError(tmp_, EIO, "read back");
    out.close();
  }
  void write(matvar_t* v, const std::string& name) {
    if (v == nullptr) throw ConfigError("export: cannot create MATLAB variable '" + name + "'");
    const int rc = Mat_VarWrite(mat_, v, MAT_COMPRESSION_ZLIB);
    Mat_VarFree(v);
    if (rc != 0) throw IoError(tmp_, EIO, "libmatio could not write variable '" + name + "'");
    names_.push_back(name);
  }
  void write_numeric(const std::string& name, matio_classes c, const std::vector<double>& real,
                     const std::vector<int64_t>& integer, std::size_t rows, std::size_t cols) {
    std::vector<uint8_t> data = column_major(c, real, integer, rows, cols);
    std::size_t dims[2] = {rows, cols};
    write(Mat_VarCreate(name.c_str(), c, mat_type(c), 2, dims, data.data(), 0), name);
  }
  void write_cell(const std::string& name, const LcmField& f, const std::vector<LcmFieldValue>& values) {
    std::size_t dims[2] = {values.size(), 1};
    matvar_t* cell = Mat_VarCreate(name.c_str(), MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0);
    if (cell == nullptr) throw ConfigError("export: cannot create MATLAB cell '" + name + "'");
    for (std::size_t i = 0; i < values.size(); ++i) {
      const LcmFieldValue& v = values[i];
      matvar_t* element = nullptr;
      if (value_kind(f.type) == LcmValueKind::kText && f.dims.empty()) {
        const std::string& s = v.text.at(0);
        std::size_t d[2] = {1, s.size()};
        element = Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UINT8, 2, d, const_cast<char*>(s.data()), 0);
      } else if (value_kind(f.type) == LcmValueKind::kText) {  // a string array: a nested cell
        std::size_t d[2] = {1, v.text.size()};
        element = Mat_VarCreate(nullptr, MAT_C_CELL, MAT_T_CELL, 2, d, nullptr, 0);
        for (std::size_t j = 0; j < v.text.size() && element != nullptr; ++j) {
          std::size_t ds[2] = {1, v.text[j].size()};
          Mat_VarSetCell(
              element, static_cast<int>(j),
              Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UINT8, 2, ds, const_cast<char*>(v.text[j].data()), 0));
        }
      } else {
        const matio_classes c = mat_class(f.type);
        std::vector<uint8_t> data = column_major(c, v.real, v.integer, 1, v.size());
        std::size_t d[2] = {1, v.size()};
        element = Mat_VarCreate(nullptr, c, mat_type(c), 2, d, data.data(), 0);
      }
      Mat_VarSetCell(cell, static_cast<int>(i), element);
    }
    write(cell, name);
  }

 private:
  /// Every variable written is in the temporary file, in order (a full disk cuts it).
  void verify() const {
    mat_t* m = Mat_Open(tmp_.c_str(), MAT_ACC_RDONLY);
    if (m == nullptr) throw IoError(tmp_, EIO, "the MATLAB file written by libmatio does not open");
    std::size_t found = 0;
    matvar_t* v = nullptr;
    while (found < names_.size() && (v = Mat_VarReadNextInfo(m)) != nullptr) {
      const bool same = v->name != nullptr && names_[found] == v->name;
      Mat_VarFree(v);
      if (!same) break;
      ++found;
    }
    Mat_Close(m);
    if (found != names_.size()) {
      throw IoError(tmp_, EIO,
                    "the MATLAB file written by libmatio holds " + std::to_string(found) + " of " +
                        std::to_string(names_.size()) + " variables (disk full?)");
    }
  }

  std::string path_;
  std::string tmp_;
  mat_t* mat_ = nullptr;
  std::vector<std::string> names_;
};

void add_to_mat(std::map<std::string, MatChannel>& channels, const DecodedEvent& e) {
  MatChannel& ch = channels[e.event.channel];
  if (ch.type == nullptr) {
    ch.type = e.type;
    ch.columns.resize(e.type->fields.size());
    for (std::size_t i = 0; i < e.type->fields.size(); ++i) ch.columns[i].field = &e.type->fields[i];
  }
  ch.log_utime.push_back(e.event.timestamp_us);
  for (std::size_t i = 0; i < ch.columns.size(); ++i) {
    MatColumn& col = ch.columns[i];
    const LcmFieldValue& v = e.message[i];
    if (value_kind(col.field->type) == LcmValueKind::kText || !col.field->fixed_size()) {
      col.cell.push_back(v);
    } else {
      col.real.insert(col.real.end(), v.real.begin(), v.real.end());
      col.integer.insert(col.integer.end(), v.integer.begin(), v.integer.end());
    }
  }
}

void write_mat(const std::string& path, const std::map<std::string, MatChannel>& channels) {
  MatFile mat(path);
  for (const auto& [channel, ch] : channels) {
    const std::string base = sanitize(channel);
    const std::size_t rows = ch.log_utime.size();
    mat.write_numeric(base + "_log_utime_us", MAT_C_INT64, {}, ch.log_utime, rows, 1);
    for (const MatColumn& col : ch.columns) {
      const std::string name = base + "_" + col.field->name;
      if (name.size() > 63)
        throw ConfigError("export: MATLAB variable name '" + name + "' is longer than 63 characters");
      if (value_kind(col.field->type) == LcmValueKind::kText || !col.field->fixed_size()) {
        mat.write_cell(name, *col.field, col.cell);
      } else {
        mat.write_numeric(name, mat_class(col.field->type), col.real, col.integer, rows, col.field->fixed_elements());
      }
    }
  }
  mat.finish();
}

}  // namespace

struct CsvExport::Impl {
  explicit Impl(const std::string& dir) : files(dir) {}
  CsvFiles files;
};
CsvExport::CsvExport(const std::string& dir) : impl_(std::make_unique<Impl>(dir)) {}
CsvExport::~CsvExport() = default;
void CsvExport::add(const DecodedEvent& e) { impl_->files.add(e); }
void CsvExport::close() { impl_->files.close(); }
const std::vector<std::string>& CsvExport::paths() const { return impl_->files.paths(); }

struct MatExport::Impl {
  std::map<std::string, MatChannel> channels;
};
MatExport::MatExport() : impl_(std::make_unique<Impl>()) {}
MatExport::~MatExport() = default;
void MatExport::add(const DecodedEvent& e) { add_to_mat(impl_->channels, e); }
void MatExport::write(const std::string& path) const { write_mat(path, impl_->channels); }

}  // namespace lucid::tools
