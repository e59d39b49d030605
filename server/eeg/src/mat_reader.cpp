#include "reach/eeg/mat_reader.hpp"

#include <matio.h>

#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace {

enum Role { kTargets = 0, kChannels = 1, kSamples = 2, kBlocks = 3 };
constexpr std::array<const char*, 4> kRoleNames = {"targets", "channels", "samples", "blocks"};
constexpr const char* kAxesAllowed =
    "a permutation of targets,channels,samples,blocks, comma separated, in MATLAB order";

struct MatCloser {
  void operator()(mat_t* m) const noexcept {
    if (m != nullptr) Mat_Close(m);
  }
};
struct VarFreer {
  void operator()(matvar_t* v) const noexcept {
    if (v != nullptr) Mat_VarFree(v);
  }
};
using MatPtr = std::unique_ptr<mat_t, MatCloser>;
using VarPtr = std::unique_ptr<matvar_t, VarFreer>;

// role_of[position] for the stored array's axes, from e.g. "channels,samples,targets,blocks".
std::array<int, 4> parse_axes(const std::string& axes) {
  std::array<int, 4> role_of{-1, -1, -1, -1};
  std::array<bool, 4> seen{false, false, false, false};
  std::size_t pos = 0, start = 0;
  for (;;) {
    const std::size_t comma = axes.find(',', start);
    std::string name = axes.substr(start, comma == std::string::npos ? std::string::npos
                                                                      : comma - start);
    while (!name.empty() && std::isspace(static_cast<unsigned char>(name.back()))) name.pop_back();
    std::size_t b = 0;
    while (b < name.size() && std::isspace(static_cast<unsigned char>(name[b]))) ++b;
    name.erase(0, b);
    for (auto& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (pos >= 4) throw InvalidArgument("MatTensorOptions::axes", "\"" + axes + "\"", kAxesAllowed);
    int role = -1;
    for (int r = 0; r < 4; ++r)
      if (name == kRoleNames[static_cast<std::size_t>(r)]) role = r;
    if (role < 0 || seen[static_cast<std::size_t>(role)])
      throw InvalidArgument("MatTensorOptions::axes", "\"" + axes + "\"", kAxesAllowed);
    seen[static_cast<std::size_t>(role)] = true;
    role_of[pos++] = role;
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (pos != 4) throw InvalidArgument("MatTensorOptions::axes", "\"" + axes + "\"", kAxesAllowed);
  return role_of;
}

const char* class_name(int c) {
  switch (c) {
    case MAT_C_EMPTY: return "empty";
    case MAT_C_CELL: return "cell";
    case MAT_C_STRUCT: return "struct";
    case MAT_C_OBJECT: return "object";
    case MAT_C_CHAR: return "char";
    case MAT_C_SPARSE: return "sparse";
    case MAT_C_DOUBLE: return "double";
    case MAT_C_SINGLE: return "single";
    case MAT_C_INT8: return "int8";
    case MAT_C_UINT8: return "uint8";
    case MAT_C_INT16: return "int16";
    case MAT_C_UINT16: return "uint16";
    case MAT_C_INT32: return "int32";
    case MAT_C_UINT32: return "uint32";
    case MAT_C_INT64: return "int64";
    case MAT_C_UINT64: return "uint64";
    case MAT_C_FUNCTION: return "function";
    case MAT_C_OPAQUE: return "opaque";
    default: return "unknown";
  }
}

// Byte size of one element of a numeric class, 0 for the others.
std::size_t numeric_size(int c) {
  switch (c) {
    case MAT_C_DOUBLE: return 8;
    case MAT_C_SINGLE: return 4;
    case MAT_C_INT8: case MAT_C_UINT8: return 1;
    case MAT_C_INT16: case MAT_C_UINT16: return 2;
    case MAT_C_INT32: case MAT_C_UINT32: return 4;
    case MAT_C_INT64: case MAT_C_UINT64: return 8;
    default: return 0;
  }
}

std::string dims_text(const matvar_t* v) {
  std::string s = "[";
  for (int k = 0; k < v->rank; ++k) {
    if (k > 0) s += " x ";
    s += std::to_string(v->dims[k]);
  }
  return s + "]";
}

std::string dims_text_of(const std::array<std::size_t, 4>& d) {
  return "[" + std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]) +
         " x " + std::to_string(d[3]) + "]";
}

std::string variable_list(mat_t* mat) {
  std::string names;
  if (Mat_Rewind(mat) != 0) return "(could not list them)";
  for (int guard = 0; guard < 10000; ++guard) {
    VarPtr v(Mat_VarReadNextInfo(mat));
    if (!v) break;
    if (v->name == nullptr) continue;
    if (!names.empty()) names += ", ";
    names += v->name;
  }
  return names.empty() ? "(none)" : names;
}

struct Layout {
  std::array<std::size_t, 4> size{};    // by role
  std::array<std::size_t, 4> stride{};  // by role, in elements, column-major
};

template <class T>
void fill_epochs(const void* raw, const Layout& L, std::size_t onset, std::size_t keep,
                 Epochs& out) {
  const T* p = static_cast<const T*>(raw);
  const std::size_t n_t = L.size[kTargets], n_c = L.size[kChannels], n_b = L.size[kBlocks];
  for (std::size_t b = 0; b < n_b; ++b)
    for (std::size_t t = 0; t < n_t; ++t) {
      Eigen::MatrixXd m(static_cast<Eigen::Index>(n_c), static_cast<Eigen::Index>(keep));
      const std::size_t base = b * L.stride[kBlocks] + t * L.stride[kTargets];
      for (std::size_t s = 0; s < keep; ++s) {
        const std::size_t bs = base + (onset + s) * L.stride[kSamples];
        for (std::size_t c = 0; c < n_c; ++c)
          m(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(s)) =
              static_cast<double>(p[bs + c * L.stride[kChannels]]);
      }
      out.trials.push_back(std::move(m));
      out.labels.push_back(static_cast<int>(t));
      out.blocks.push_back(static_cast<int>(b));
    }
}

// The options that do not depend on the file; returns the role of each stored axis.
std::array<int, 4> check_options(const MatTensorOptions& options) {
  if (options.variable.empty())
    throw InvalidArgument("MatTensorOptions::variable", "\"\"", "the name of a MAT variable");
  const std::array<int, 4> role_of = parse_axes(options.axes);
  if (!(std::isfinite(options.srate_hz) && options.srate_hz > 0.0))
    throw InvalidArgument("MatTensorOptions::srate_hz", std::to_string(options.srate_hz),
                          "a finite rate > 0 Hz");
  if (options.frequencies_hz.empty())
    throw InvalidArgument("MatTensorOptions::frequencies_hz", "an empty list",
                          "one stimulus frequency per target");
  for (double f : options.frequencies_hz)
    if (!(std::isfinite(f) && f > 0.0))
      throw InvalidArgument("MatTensorOptions::frequencies_hz", std::to_string(f),
                            "finite frequencies > 0 Hz");
  if (options.onset_sample < 0)
    throw InvalidArgument("MatTensorOptions::onset_sample", std::to_string(options.onset_sample),
                          ">= 0");
  if (options.n_samples != -1 && options.n_samples <= 0)
    throw InvalidArgument("MatTensorOptions::n_samples", std::to_string(options.n_samples),
                          "-1 (all samples from onset) or > 0");
  return role_of;
}

void check_var(const matvar_t* v, const std::string& who, const std::string& axes) {
  if (numeric_size(v->class_type) == 0)
    throw DataError("bad_type", who + ": expected a numeric array (double, single or integer), "
                                      "found class " + class_name(v->class_type));
  if (v->isComplex)
    throw DataError("bad_type", who + ": expected real data, found a complex " +
                                    std::string(class_name(v->class_type)) + " array");
  if (v->rank < 2 || v->dims == nullptr)
    throw DataError("bad_shape", who + ": expected a 4-D array (" + axes +
                                     "), found rank " + std::to_string(v->rank));
}

// MATLAB drops trailing singleton dimensions: a rank-3 array is a 4-D one with 1 as its last
// axis. Extra trailing dimensions are accepted only if they are 1.
std::array<std::size_t, 4> shape_of(const matvar_t* v, const std::string& who, const std::string& axes) {
  std::array<std::size_t, 4> d{1, 1, 1, 1};
  bool ok = v->rank >= 3;
  for (int k = 0; k < v->rank; ++k) {
    if (k < 4)
      d[static_cast<std::size_t>(k)] = v->dims[k];
    else if (v->dims[k] != 1)
      ok = false;
  }
  if (!ok)
    throw DataError("bad_shape", who + ": expected a 4-D array (" + axes +
                                     "), found rank " + std::to_string(v->rank) + " " +
                                     dims_text(v));
  for (std::size_t k = 0; k < 4; ++k)
    if (d[k] == 0)
      throw DataError("bad_shape", who + ": expected non-empty axes (" + axes +
                                       "), found " + dims_text(v));
  return d;
}

// The stored axes by role, numel the element count, checked against what the file can hold.
Layout layout_of(const std::array<std::size_t, 4>& dims, const std::array<int, 4>& role_of, std::size_t stored_elem,
                 const fs::path& path, const std::string& who, std::size_t& numel) {
  Layout L;
  numel = 1;
  for (std::size_t k = 0; k < 4; ++k) {
    const auto role = static_cast<std::size_t>(role_of[k]);
    L.size[role] = dims[k];
    L.stride[role] = numel;
    if (numel > std::numeric_limits<std::size_t>::max() / 8 / dims[k])
      throw DataError("bad_shape", who + ": the array is too large");
    numel *= dims[k];
  }
  // A corrupt header must not make libmatio allocate terabytes: even zlib-compressed data
  // (MAT v5 compression, v7.3 deflate) cannot shrink by more than about 1032:1.
  std::error_code ec;
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (!ec && static_cast<double>(numel) * static_cast<double>(stored_elem) >
                 static_cast<double>(file_size) * 1100.0 + 1048576.0)
    throw DataError("bad_shape", who + ": the header announces " + dims_text_of(dims) +
                                     " elements, more than a " + std::to_string(file_size) +
                                     "-byte file can hold");
  return L;
}

// The samples of every epoch kept: from onset, keep of them.
struct Window {
  std::size_t onset = 0, keep = 0;
};

// The options that depend on the shape.
Window check_window(const MatTensorOptions& options, const Layout& L, const std::string& who) {
  const std::size_t n_t = L.size[kTargets], n_c = L.size[kChannels], n_s = L.size[kSamples];
  const std::string shape = "targets=" + std::to_string(n_t) + ", channels=" + std::to_string(n_c) +
                            ", samples=" + std::to_string(n_s) +
                            ", blocks=" + std::to_string(L.size[kBlocks]);
  if (options.frequencies_hz.size() != n_t)
    throw InvalidArgument("MatTensorOptions::frequencies_hz",
                          std::to_string(options.frequencies_hz.size()) + " frequencies",
                          "one per target: " + std::to_string(n_t) + " targets in " + who + " (" +
                              shape + ")");
  if (!options.channel_names.empty() && options.channel_names.size() != n_c)
    throw InvalidArgument("MatTensorOptions::channel_names",
                          std::to_string(options.channel_names.size()) + " names",
                          "none or one per channel: " + std::to_string(n_c) + " channels in " +
                              who);
  const auto onset = static_cast<std::size_t>(options.onset_sample);
  if (onset >= n_s)
    throw InvalidArgument("MatTensorOptions::onset_sample", std::to_string(options.onset_sample),
                          "[0, " + std::to_string(n_s) + ") for the " + std::to_string(n_s) +
                              " samples per epoch in " + who);
  std::size_t keep = n_s - onset;
  if (options.n_samples != -1) {
    const auto want = static_cast<std::size_t>(options.n_samples);
    if (want > keep)
      throw InvalidArgument("MatTensorOptions::n_samples", std::to_string(options.n_samples),
                            "[1, " + std::to_string(keep) + "]: onset_sample " +
                                std::to_string(onset) + " + n_samples must not exceed the " +
                                std::to_string(n_s) + " samples per epoch in " + who);
    keep = want;
  }
  return {onset, keep};
}

// The variable's data as epochs of doubles, whatever numeric class it is stored in.
void fill_epochs_of(const matvar_t* var, const Layout& L, const Window& w, Epochs& out, const std::string& who) {
  switch (var->class_type) {
    case MAT_C_DOUBLE: fill_epochs<double>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_SINGLE: fill_epochs<float>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_INT8: fill_epochs<std::int8_t>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_UINT8: fill_epochs<std::uint8_t>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_INT16: fill_epochs<std::int16_t>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_UINT16: fill_epochs<std::uint16_t>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_INT32: fill_epochs<std::int32_t>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_UINT32: fill_epochs<std::uint32_t>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_INT64: fill_epochs<std::int64_t>(var->data, L, w.onset, w.keep, out); break;
    case MAT_C_UINT64: fill_epochs<std::uint64_t>(var->data, L, w.onset, w.keep, out); break;
    default:
      throw DataError("bad_type", who + ": expected a numeric array, found class " +
                                      class_name(var->class_type));
  }
}

}  // namespace

Epochs read_mat_tensor(const fs::path& path, const MatTensorOptions& options) {
  const std::array<int, 4> role_of = check_options(options);

  // --- the file and the variable ---
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw DataError("not_found", path.string() + ": MAT file not found");
  if (!fs::is_regular_file(st))
    throw DataError("not_found", path.string() + ": expected a regular file, found something else");
  MatPtr mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat)
    throw DataError("parse", path.string() +
                                 ": expected a MATLAB .mat file (v4, v5 or v7.3) that libmatio "
                                 "can open, found something else or a damaged file");
  const std::string who = path.string() + ", variable '" + options.variable + "'";

  VarPtr info(Mat_VarReadInfo(mat.get(), options.variable.c_str()));
  if (!info)
    throw DataError("missing_variable", path.string() + ": expected a variable '" +
                                            options.variable +
                                            "', found variables: " + variable_list(mat.get()));
  check_var(info.get(), who, options.axes);
  const std::array<std::size_t, 4> dims = shape_of(info.get(), who, options.axes);
  const std::size_t stored_elem = numeric_size(info->class_type);
  info.reset();

  std::size_t numel = 1;
  const Layout L = layout_of(dims, role_of, stored_elem, path, who, numel);
  const Window w = check_window(options, L, who);

  // --- the data ---
  VarPtr var(Mat_VarRead(mat.get(), options.variable.c_str()));
  if (!var)
    throw DataError("parse", who + ": libmatio could not read the variable's data (damaged file?)");
  check_var(var.get(), who, options.axes);
  if (shape_of(var.get(), who, options.axes) != dims)
    throw DataError("parse", who + ": the variable's shape changed between reads");
  const std::size_t elem = numeric_size(var->class_type);
  if (var->data == nullptr || var->data_size != static_cast<int>(elem) ||
      var->nbytes < numel * elem)
    throw DataError("truncated", who + ": expected " + std::to_string(numel) + " elements of " +
                                     std::to_string(elem) + " bytes (" +
                                     class_name(var->class_type) + "), found " +
                                     std::to_string(var->data == nullptr ? 0 : var->nbytes) +
                                     " bytes of data");

  const std::size_t n_t = L.size[kTargets], n_c = L.size[kChannels];
  Epochs out;
  out.srate_hz = options.srate_hz;
  out.frequencies_hz = options.frequencies_hz;
  if (options.channel_names.empty()) {
    for (std::size_t c = 0; c < n_c; ++c) out.channel_names.push_back("ch" + std::to_string(c + 1));
  } else {
    out.channel_names = options.channel_names;
  }
  const std::size_t n_trials = n_t * L.size[kBlocks];
  out.trials.reserve(n_trials);
  out.labels.reserve(n_trials);
  out.blocks.reserve(n_trials);
  fill_epochs_of(var.get(), L, w, out, who);
  for (std::size_t k = 0; k < out.trials.size(); ++k)
    if (!out.trials[k].allFinite())
      throw DataError("non_finite", who + ": expected finite samples, found NaN/infinite values "
                                          "in the epoch of target " +
                                          std::to_string(out.labels[k]) + ", block " +
                                          std::to_string(out.blocks[k]));
  return out;
}

}  // namespace reach::eeg
