#include "data/dataset.h"

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <numeric>
#include <random>

#include "common/error.h"
#include "common/isolated.h"
#include "common/log.h"

namespace fdp::data {
namespace {

// Limits on what a file may make this process allocate.
constexpr uint64_t kMaxArrayBytes = uint64_t(4) << 30;  // one dataset, once read
constexpr size_t kMaxStringBytes = size_t(1) << 20;     // one fixed-length string

void quiet_hdf5() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

// The innermost message of the current HDF5 error stack ("" if none).
std::string hdf5_error() {
  std::string msg;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
        auto* s = static_cast<std::string*>(out);
        if (e->desc && *e->desc) *s = e->desc;  // keep the last (innermost) description
        (void)n;
        return 0;
      },
      &msg);
  H5Eclear2(H5E_DEFAULT);
  return msg.empty() ? "unknown HDF5 error" : msg;
}

// RAII handle for any HDF5 id.
class Hid {
 public:
  Hid() = default;
  Hid(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Hid() { reset(); }
  Hid(Hid&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Hid& operator=(Hid&& o) noexcept {
    reset();
    id_ = o.id_, close_ = o.close_, o.id_ = -1;
    return *this;
  }
  void reset() {
    if (id_ >= 0 && close_) close_(id_);
    id_ = -1;
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

bool exists(hid_t loc, const std::string& path) {
  // Check each component: H5Lexists fails on a missing intermediate group.
  size_t pos = 0;
  while (true) {
    size_t next = path.find('/', pos);
    std::string prefix = path.substr(0, next);
    if (H5Lexists(loc, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (next == std::string::npos) return true;
    pos = next + 1;
  }
}

Hid make_group(hid_t loc, const std::string& name) {
  return Hid(H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
}

void write_string_attr(hid_t loc, const char* name, const std::string& value) {
  Hid type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  Hid space(H5Screate(H5S_SCALAR), H5Sclose);
  Hid attr(H5Acreate2(loc, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok() || H5Awrite(attr.get(), type.get(), value.c_str()) < 0)
    fail("HDF5: cannot write attribute {}: {}", name, hdf5_error());
}

void write_int_attr(hid_t loc, const char* name, int64_t value) {
  Hid space(H5Screate(H5S_SCALAR), H5Sclose);
  Hid attr(H5Acreate2(loc, name, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.ok() || H5Awrite(attr.get(), H5T_NATIVE_INT64, &value) < 0)
    fail("HDF5: cannot write attribute {}: {}", name, hdf5_error());
}

void write_array(hid_t loc, const std::string& name, const Array& a, const std::string& where) {
  std::vector<hsize_t> dims(a.shape.begin(), a.shape.end());
  Hid space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  hid_t file_type = a.dtype == Array::Dtype::kUint8     ? H5T_STD_U8LE
                    : a.dtype == Array::Dtype::kFloat32 ? H5T_IEEE_F32LE
                                                        : H5T_IEEE_F64LE;
  Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (a.dtype == Array::Dtype::kUint8 && dims.size() >= 2 && dims[0] > 0) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = 1;
    H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data());
    H5Pset_deflate(dcpl.get(), 4);
  }
  Hid ds(
      H5Dcreate2(loc, name.c_str(), file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
      H5Dclose);
  if (!ds.ok()) fail("HDF5 {}: cannot create dataset {}/{}: {}", where, where, name, hdf5_error());
  herr_t rc =
      a.dtype == Array::Dtype::kUint8
          ? H5Dwrite(ds.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.u8.data())
          : H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.f.data());
  if (rc < 0) fail("HDF5 {}: cannot write dataset {}: {}", where, name, hdf5_error());
}

void write_string_list(hid_t loc, const std::string& name, const std::vector<std::string>& v) {
  size_t len = 1;
  for (const auto& s : v) len = std::max(len, s.size());
  std::vector<char> buf(len * v.size(), '\0');
  for (size_t i = 0; i < v.size(); ++i) std::memcpy(buf.data() + i * len, v[i].data(), v[i].size());
  Hid type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), len);
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  hsize_t dims[1] = {v.size()};
  Hid space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  Hid ds(
      H5Dcreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
      H5Dclose);
  if (!ds.ok() ||
      (!v.empty() && H5Dwrite(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0))
    fail("HDF5: cannot write string list {}: {}", name, hdf5_error());
}

// An attribute is one value: a file whose attribute holds several (an array) would have
// H5Aread write them all into room for one.
void require_scalar_attr(hid_t attr, const char* name, const std::string& where) {
  Hid space(H5Aget_space(attr), H5Sclose);
  const hssize_t n = space.ok() ? H5Sget_simple_extent_npoints(space.get()) : -1;
  if (n != 1) fail("dataset {}: attribute {} holds {} values, expected one", where, name, n);
}

// Reads a string attribute (fixed or variable length); false if absent or not a string.
bool read_string_attr(hid_t loc, const char* name, std::string* out, const std::string& where) {
  if (H5Aexists(loc, name) <= 0) return false;
  Hid attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  Hid type(H5Aget_type(attr.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING) return false;
  require_scalar_attr(attr.get(), name, where);
  if (H5Tis_variable_str(type.get()) > 0) {
    Hid mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));  // h5py writes UTF-8
    char* s = nullptr;
    if (H5Aread(attr.get(), mem.get(), &s) < 0) return false;
    *out = s ? s : "";
    H5free_memory(s);
    return true;
  }
  size_t n = H5Tget_size(type.get());
  if (n == 0 || n > kMaxStringBytes)
    fail("dataset {}: attribute {} is a string of {} bytes (at most {})", where, name, n,
         kMaxStringBytes);
  std::vector<char> buf(n + 1, '\0');
  if (H5Aread(attr.get(), type.get(), buf.data()) < 0) return false;
  *out = std::string(buf.data(), strnlen(buf.data(), n));
  return true;
}

// Reads a numeric scalar attribute; false if absent or not numeric.
// Why HDF5 must not be asked to convert values of this file type ("" when it may). libhdf5
// trusts a type's size and bit fields: a corrupt precision or offset made its integer
// conversion (H5T__bit_find) read past the value, and a corrupt size of gigabytes made H5Dread
// allocate that much per element (both found by fuzzing), so they are checked first.
std::string number_type_problem(hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (cls == H5T_INTEGER) {
    if (size != 1 && size != 2 && size != 4 && size != 8)
      return fmt::format("an integer type of {} bytes", size);
  } else if (cls == H5T_FLOAT) {
    if (size != 4 && size != 8) return fmt::format("a float type of {} bytes", size);
  } else {
    return fmt::format("a type of class {} ({} bytes), not a number", static_cast<int>(cls), size);
  }
  const size_t bits = 8 * size, precision = H5Tget_precision(type);
  const int offset = H5Tget_offset(type);
  if (precision == 0 || offset < 0 || static_cast<size_t>(offset) + precision > bits)
    return fmt::format("a precision of {} bits at offset {} in a {}-bit type", precision, offset,
                       bits);
  if (cls == H5T_FLOAT) {
    size_t spos = 0, epos = 0, esize = 0, mpos = 0, msize = 0;
    if (H5Tget_fields(type, &spos, &epos, &esize, &mpos, &msize) < 0 || spos >= bits ||
        esize == 0 || msize == 0 || epos + esize > bits || mpos + msize > bits)
      return fmt::format("float fields sign {} exponent {}+{} mantissa {}+{} in {} bits", spos,
                         epos, esize, mpos, msize, bits);
  }
  return "";
}

bool read_int_attr(hid_t loc, const char* name, int64_t* out, const std::string& where) {
  if (H5Aexists(loc, name) <= 0) return false;
  Hid attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose);
  Hid type(H5Aget_type(attr.get()), H5Tclose);
  auto cls = H5Tget_class(type.get());
  if (cls != H5T_INTEGER && cls != H5T_FLOAT) return false;
  if (const auto problem = number_type_problem(type.get()); !problem.empty())
    fail("dataset {}: attribute {} has {}", where, name, problem);
  require_scalar_attr(attr.get(), name, where);
  if (cls == H5T_INTEGER) return H5Aread(attr.get(), H5T_NATIVE_INT64, out) >= 0;
  double d;
  if (H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &d) < 0) return false;
  if (!std::isfinite(d) || std::abs(d) > 9.0e18)
    fail("dataset {}: attribute {} = {} is not an integer", where, name, d);
  *out = static_cast<int64_t>(d);
  return true;
}

// The extents of dataset `name`'s dataspace, as the file declares them.
std::vector<size_t> dataset_shape(hid_t ds, const std::string& where, const std::string& name) {
  Hid space(H5Dget_space(ds), H5Sclose);
  const int rank = space.ok() ? H5Sget_simple_extent_ndims(space.get()) : -1;
  if (rank < 0) fail("dataset {}: cannot read the dataspace of {}: {}", where, name, hdf5_error());
  std::vector<hsize_t> dims(rank);
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr) < 0)
    fail("dataset {}: cannot read the extents of {}: {}", where, name, hdf5_error());
  return std::vector<size_t>(dims.begin(), dims.end());
}

// uint8 datasets (images) stay bytes when read; every other number is read as a double.
bool is_uint8(hid_t type) {
  return H5Tget_class(type) == H5T_INTEGER && H5Tget_size(type) == 1 &&
         H5Tget_sign(type) == H5T_SGN_NONE;
}

// Bytes per element once read.
size_t memory_element_size(hid_t ds) {
  Hid type(H5Dget_type(ds), H5Tclose);
  return is_uint8(type.get()) ? 1 : sizeof(double);
}

// The element count `shape` declares, refused (before anything is allocated) when it
// overflows or would take more than kMaxArrayBytes at `element_size` bytes each: extents are
// the file's claim, and a chunked dataset can claim any extent while storing nothing.
size_t element_count(const std::vector<size_t>& shape, size_t element_size,
                     const std::string& where, const std::string& name) {
  uint64_t n = 1;
  for (auto d : shape) {
    if (d != 0 && n > kMaxArrayBytes / element_size / d)
      fail("dataset {}: {} declares shape [{}]: more than {} bytes to read", where, name,
           fmt::join(shape, ", "), kMaxArrayBytes);
    n *= d;
  }
  return n;
}

// Deflate, the one compression filter robomimic and LIBERO files use, expands its input at
// most 1032:1; a dataset that declares much more than that over what it stores would be read
// mostly from fill values of chunks never written: a file of a few kilobytes could otherwise
// make its reader allocate kMaxArrayBytes per array.
constexpr uint64_t kMaxExpansion = 1100;
constexpr uint64_t kSmallArrayBytes = uint64_t(1) << 20;  // below this, no storage check

// A chunk is read whole into a buffer of its size (and filled first): a file of kilobytes that
// declares chunks of 800 MB made every read of it fill 800 MB (found by fuzzing). fdp's writer
// uses a row per chunk; robomimic's files use at most a few MiB.
constexpr uint64_t kMaxChunkBytes = uint64_t(64) << 20;

// "" when dataset `ds` (of extents `shape`, non-empty, `element_size` bytes per element once
// read) has all its storage written in chunks a reader can afford; else what is wrong, and why
// it matters. Unwritten storage reads as the fill value: a partly written array (a writer that
// stopped) would pass its zeros off as demonstration data. A chunked dataset must hold every
// chunk its extents span (its storage size cannot tell: compression makes it smaller), a
// contiguous one its whole block.
std::string storage_problem(hid_t ds, const std::vector<size_t>& shape, size_t element_size) {
  constexpr const char* kFill = ": its unwritten part would be read as fill values";
  Hid dcpl(H5Dget_create_plist(ds), H5Pclose);
  if (!dcpl.ok()) return "of unknown layout";
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  if (layout == H5D_COMPACT) return "";
  if (layout == H5D_CONTIGUOUS) {
    H5D_space_status_t status = H5D_SPACE_STATUS_ERROR;
    if (H5Dget_space_status(ds, &status) < 0) return "of unknown storage state";
    return status == H5D_SPACE_STATUS_ALLOCATED ? "" : std::string("never written") + kFill;
  }
  if (layout != H5D_CHUNKED)
    return fmt::format("of layout {}, not compact, contiguous or chunked",
                       static_cast<int>(layout));
  std::vector<hsize_t> chunk(shape.size());
  if (H5Pget_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()) !=
      static_cast<int>(chunk.size()))
    return "chunked without a chunk shape of its rank";
  uint64_t needed = 1, chunk_bytes = element_size;
  for (size_t i = 0; i < shape.size(); ++i) {
    if (chunk[i] == 0) return "chunked with a zero chunk extent";
    // Extents are bounded (element_count), so `needed` cannot overflow; a chunk's are not.
    needed *= (shape[i] + chunk[i] - 1) / chunk[i];
    chunk_bytes = chunk[i] > kMaxChunkBytes
                      ? kMaxChunkBytes + 1
                      : std::min<uint64_t>(chunk_bytes * chunk[i], kMaxChunkBytes + 1);
  }
  if (chunk_bytes > kMaxChunkBytes)
    return fmt::format(
        "chunked in [{}]: more than {} bytes per chunk, each of which a read allocates and fills",
        fmt::join(chunk, ", "), kMaxChunkBytes);
  hsize_t written = 0;
  Hid space(H5Dget_space(ds), H5Sclose);
  if (!space.ok() || H5Dget_num_chunks(ds, space.get(), &written) < 0)
    return "of unknown storage state";
  if (written >= needed) return "";
  return (written == 0
              ? std::string("never written")
              : fmt::format("only partly written ({} of its {} chunks)", written, needed)) +
         kFill;
}

// The extents of dataset `name`, checked as element_count does and against the bytes the file
// stores for it.
std::vector<size_t> declared_shape(hid_t ds, const std::string& where, const std::string& name) {
  // The file's element type, before any read (number_type_problem).
  {
    Hid type(H5Dget_type(ds), H5Tclose);
    const auto problem = type.ok() ? number_type_problem(type.get()) : "no readable type";
    if (!problem.empty())
      fail(
          "dataset {}: {} has {}: expected float32, float64 or an integer of 1, 2, 4 or 8 "
          "bytes",
          where, name, problem);
  }
  auto shape = dataset_shape(ds, where, name);
  const uint64_t bytes = element_count(shape, memory_element_size(ds), where, name) *
                         uint64_t{memory_element_size(ds)};
  // Unwritten storage reads as the fill value: a partly written array (a writer that stopped)
  // would pass its zeros off as demonstration data, and a hostile one costs its reader a fill
  // of every declared byte.
  if (bytes > 0) {
    const std::string problem = storage_problem(ds, shape, memory_element_size(ds));
    if (!problem.empty())
      fail("dataset {}: {} (shape [{}]) is {}", where, name, fmt::join(shape, ", "), problem);
  }
  const uint64_t stored = H5Dget_storage_size(ds);
  if (bytes > kSmallArrayBytes && bytes / kMaxExpansion > stored)
    fail(
        "dataset {}: {} declares shape [{}] ({} bytes once read) but stores {} bytes: more than "
        "compression could expand (chunks never written?)",
        where, name, fmt::join(shape, ", "), bytes, stored);
  return shape;
}

int64_t demo_number(const std::string& name) {
  auto pos = name.find_last_of('_');
  if (pos == std::string::npos) return -1;
  try {
    return std::stoll(name.substr(pos + 1));
  } catch (...) {
    return -1;
  }
}

std::vector<std::string> list_children(hid_t group) {
  std::vector<std::string> names;
  H5Literate(
      group, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr,
      [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
        static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &names);
  return names;
}

}  // namespace

size_t Array::row_size(const std::vector<size_t>& shape) {
  size_t n = 1;
  for (size_t i = 1; i < shape.size(); ++i) n *= shape[i];
  return n;
}

Array Array::float64(std::vector<size_t> shape, std::vector<double> values) {
  Array a;
  a.dtype = Dtype::kFloat64;
  a.shape = std::move(shape);
  a.f = std::move(values);
  return a;
}

Array Array::bytes(std::vector<size_t> shape, std::vector<uint8_t> values) {
  Array a;
  a.dtype = Dtype::kUint8;
  a.shape = std::move(shape);
  a.u8 = std::move(values);
  return a;
}

const Array* Demo::find_obs(const std::string& key) const {
  for (const auto& kv : obs)
    if (kv.first == key) return &kv.second;
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
// Writer

DatasetWriter::DatasetWriter(std::string path, std::string env_args_json)
    : path_(std::move(path)), env_args_(std::move(env_args_json)) {
  quiet_hdf5();
  tmp_path_ = path_ + ".tmp-" + std::to_string(::getpid());
  file_ = H5Fcreate(tmp_path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file_ < 0) fail("dataset {}: cannot create {}: {}", path_, tmp_path_, hdf5_error());
  data_group_ = H5Gcreate2(file_, "data", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (data_group_ < 0) fail("dataset {}: cannot create group data: {}", path_, hdf5_error());
}

DatasetWriter::~DatasetWriter() {
  if (data_group_ >= 0) H5Gclose(data_group_);
  if (file_ >= 0) H5Fclose(file_);
  if (!committed_) std::remove(tmp_path_.c_str());
}

void DatasetWriter::add(const Demo& demo) {
  const std::string name = "demo_" + std::to_string(count_);
  const std::string where = path_ + ", group data/" + name;
  const size_t T = demo.actions.rows();
  if (T == 0) fail("dataset {}: demo has no actions", where);
  const auto check = [&](const std::string& key, const Array& a) {
    if (a.rows() != T) fail("dataset {}: {} has {} rows, actions has {}", where, key, a.rows(), T);
    size_t n = a.rows() * a.row_size();
    size_t have = a.dtype == Array::Dtype::kUint8 ? a.u8.size() : a.f.size();
    if (n != have) fail("dataset {}: {} has shape of {} values but holds {}", where, key, n, have);
  };
  check("actions", demo.actions);
  for (const auto& kv : demo.obs) check("obs/" + kv.first, kv.second);
  if (!demo.rewards.shape.empty()) check("rewards", demo.rewards);
  if (!demo.dones.shape.empty()) check("dones", demo.dones);
  if (!demo.states.shape.empty()) check("states", demo.states);

  Hid g = make_group(data_group_, name);
  if (!g.ok()) fail("dataset {}: cannot create group: {}", where, hdf5_error());
  write_int_attr(g.get(), "num_samples", static_cast<int64_t>(T));
  write_string_attr(g.get(), "task", demo.task);
  write_string_attr(g.get(), "strategy", demo.strategy);
  write_int_attr(g.get(), "seed", demo.seed);
  write_int_attr(g.get(), "task_id", demo.task_id);
  Hid obs = make_group(g.get(), "obs");
  for (const auto& kv : demo.obs) write_array(obs.get(), kv.first, kv.second, where + "/obs");
  write_array(g.get(), "actions", demo.actions, where);
  if (!demo.rewards.shape.empty()) write_array(g.get(), "rewards", demo.rewards, where);
  if (!demo.dones.shape.empty()) write_array(g.get(), "dones", demo.dones, where);
  if (!demo.states.shape.empty()) write_array(g.get(), "states", demo.states, where);
  ++count_;
  total_ += T;
}

void DatasetWriter::commit(double valid_fraction, uint64_t split_seed) {
  if (committed_) fail("dataset {}: commit() called twice", path_);
  write_int_attr(data_group_, "total", static_cast<int64_t>(total_));
  write_string_attr(data_group_, "env_args", env_args_);
  write_string_attr(file_, "env_args", env_args_);
  std::vector<int> order(count_);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(split_seed);
  for (int i = count_ - 1; i > 0; --i) std::swap(order[i], order[rng() % (i + 1)]);
  int n_valid = static_cast<int>(std::lround(valid_fraction * count_));
  if (valid_fraction > 0 && count_ >= 2) n_valid = std::max(n_valid, 1);
  n_valid = std::min(n_valid, std::max(count_ - 1, 0));
  std::vector<int> valid(order.begin(), order.begin() + n_valid);
  std::vector<int> train(order.begin() + n_valid, order.end());
  std::sort(valid.begin(), valid.end());
  std::sort(train.begin(), train.end());
  const auto names = [](const std::vector<int>& v) {
    std::vector<std::string> out;
    for (int i : v) out.push_back("demo_" + std::to_string(i));
    return out;
  };
  Hid mask = make_group(file_, "mask");
  write_string_list(mask.get(), "train", names(train));
  write_string_list(mask.get(), "valid", names(valid));
  mask.reset();
  H5Gclose(data_group_);
  data_group_ = -1;
  if (H5Fclose(file_) < 0)
    fail("dataset {}: closing {} failed: {}", path_, tmp_path_, hdf5_error());
  file_ = -1;
  std::error_code ec;
  std::filesystem::rename(tmp_path_, path_, ec);
  if (ec) fail("dataset {}: cannot rename {} into place: {}", path_, tmp_path_, ec.message());
  committed_ = true;
  fdp::log::get("data")->info("wrote {} ({} demos, {} samples, {} valid)", path_, count_, total_,
                              n_valid);
}

// ---------------------------------------------------------------------------------------------
// Reader

namespace {
// Runs `open_and_read` in a child process (DatasetReader::Isolation) and refuses the file,
// naming it, unless the child read it without an error; an error the child threw is rethrown
// as it was.
void check_in_child(const std::string& path, const CheckLimits& limits,
                    const std::function<void()>& open_and_read) {
  const auto o = isolated::run(open_and_read, limits.timeout, limits.memory_bytes);
  using Kind = isolated::Outcome::Kind;
  switch (o.kind) {
    case Kind::kOk:
      return;
    case Kind::kError:
      throw InputError(o.message);
    case Kind::kCrashed:
      fail(
          "dataset {}: reading it crashed the HDF5 library in the process that checks a file "
          "first ({}): the file is corrupt or hostile and is refused",
          path, o.message);
    case Kind::kTimedOut:
      fail(
          "dataset {}: the process that checks a file first did not finish within {} s ({}): "
          "the file is refused",
          path, limits.timeout.count(), o.message);
    case Kind::kOverMemory:
      fail(
          "dataset {}: reading it in the process that checks a file first took more memory than "
          "the check allows ({}; its own buffers stay under {} MiB): the file is refused",
          path, o.message, DatasetReader::kCheckSlabBytes >> 20);
    case Kind::kNotStarted:
      fail("dataset {}: cannot start the process that checks a file first: {}", path, o.message);
  }
}
}  // namespace

DatasetReader::DatasetReader(std::string path, Isolation isolation, CheckLimits limits)
    : path_(std::move(path)) {
  if (isolation == Isolation::kCheckInChild) {
    std::error_code ec;
    const auto bytes = std::filesystem::file_size(path_, ec);
    const bool whole = !ec && bytes <= kWholeCheckBytes;
    check_in_child(path_, limits,
                   [&] { DatasetReader(path_, Isolation::kInProcess).read_everything(whole); });
  }
  quiet_hdf5();
  if (!std::filesystem::exists(path_)) fail("dataset {}: no such file", path_);
  if (H5Fis_hdf5(path_.c_str()) <= 0) {
    H5Eclear2(H5E_DEFAULT);
    fail("dataset {}: not an HDF5 file (or its superblock is truncated)", path_);
  }
  file_ = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file_ < 0) fail("dataset {}: cannot open (truncated or corrupt?): {}", path_, hdf5_error());
  index();
}

DatasetReader::DatasetReader(std::string name, const void* image, size_t size, Isolation isolation,
                             CheckLimits limits)
    : path_(std::move(name)) {
  // Before any child: bytes that are not an HDF5 image cost no fork.
  static constexpr char kSignature[] = "\x89HDF\r\n\x1a\n";
  if (size < 8 || std::memcmp(image, kSignature, 8) != 0)
    fail("dataset {}: not an HDF5 file image ({} bytes, no signature at offset 0)", path_, size);
  if (isolation == Isolation::kCheckInChild) {
    check_in_child(path_, limits, [&] {
      DatasetReader(path_, image, size, Isolation::kInProcess)
          .read_everything(size <= kWholeCheckBytes);
    });
  }
  quiet_hdf5();
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  // The core driver serves the file from memory; no backing store is ever written.
  if (!fapl.ok() || H5Pset_fapl_core(fapl.get(), 1 << 16, 0) < 0 ||
      H5Pset_file_image(fapl.get(), const_cast<void*>(image), size) < 0)
    fail("dataset {}: cannot set up an in-memory file: {}", path_, hdf5_error());
  file_ = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, fapl.get());
  if (file_ < 0) fail("dataset {}: cannot open (truncated or corrupt?): {}", path_, hdf5_error());
  index();
}

void DatasetReader::index() {
  try {
    index_demos();
  } catch (...) {
    H5Fclose(file_);
    file_ = -1;
    throw;
  }
}

void DatasetReader::index_demos() {
  if (!exists(file_, "data"))
    fail("dataset {}: no group 'data' (not a robomimic-layout file)", path_);
  Hid data(H5Gopen2(file_, "data", H5P_DEFAULT), H5Gclose);
  if (!data.ok()) fail("dataset {}, group data: cannot open: {}", path_, hdf5_error());
  for (const auto& n : list_children(data.get())) {
    // Only the type: all of the info also sizes each group's B-tree and heap, which loads them,
    // and a file of 20 KB whose groups claim large heaps made that take 1 GiB.
    H5O_info_t oi;
    if (H5Oget_info_by_name2(data.get(), n.c_str(), &oi, H5O_INFO_BASIC, H5P_DEFAULT) < 0)
      fail("dataset {}, group data/{}: cannot read object info (truncated file?): {}", path_, n,
           hdf5_error());
    if (oi.type == H5O_TYPE_GROUP) demo_names_.push_back(n);
  }
  std::sort(demo_names_.begin(), demo_names_.end(), [](const auto& a, const auto& b) {
    auto na = demo_number(a), nb = demo_number(b);
    return na != nb ? na < nb : a < b;
  });
  if (demo_names_.empty()) fail("dataset {}, group data: no demos", path_);

  for (const auto& name : demo_names_) {
    const std::string where = path_ + ", group data/" + name;
    Hid g(H5Gopen2(data.get(), name.c_str(), H5P_DEFAULT), H5Gclose);
    if (!g.ok()) fail("dataset {}: cannot open: {}", where, hdf5_error());
    DemoInfo info;
    info.name = name;
    if (!exists(g.get(), "actions")) fail("dataset {}: no 'actions' dataset", where);
    Hid act(H5Dopen2(g.get(), "actions", H5P_DEFAULT), H5Dclose);
    if (!act.ok()) fail("dataset {}: cannot open actions: {}", where, hdf5_error());
    info.action_shape = declared_shape(act.get(), where, "actions");
    if (info.action_shape.size() != 2)
      fail("dataset {}: actions must be 2-D [T, A], has rank {}", where, info.action_shape.size());
    info.num_samples = info.action_shape[0];
    int64_t ns = -1;
    if (read_int_attr(g.get(), "num_samples", &ns, where) &&
        ns != static_cast<int64_t>(info.num_samples))
      fail("dataset {}: attribute num_samples = {} but actions has {} rows", where, ns,
           info.num_samples);
    for (const char* key : {"rewards", "dones", "states"}) {
      if (!exists(g.get(), key)) continue;
      Hid ds(H5Dopen2(g.get(), key, H5P_DEFAULT), H5Dclose);
      if (!ds.ok()) fail("dataset {}: cannot open {}: {}", where, key, hdf5_error());
      auto shape = declared_shape(ds.get(), where, key);
      if (shape.empty() || shape[0] != info.num_samples)
        fail("dataset {}: {} has {} rows, actions has {}", where, key, shape.empty() ? 0 : shape[0],
             info.num_samples);
    }
    if (exists(g.get(), "obs")) {
      Hid obs(H5Gopen2(g.get(), "obs", H5P_DEFAULT), H5Gclose);
      if (!obs.ok()) fail("dataset {}: cannot open obs: {}", where, hdf5_error());
      for (const auto& key : list_children(obs.get())) {
        Hid ds(H5Dopen2(obs.get(), key.c_str(), H5P_DEFAULT), H5Dclose);
        if (!ds.ok()) fail("dataset {}/obs: cannot open {}: {}", where, key, hdf5_error());
        auto shape = declared_shape(ds.get(), where + "/obs", key);
        if (shape.empty() || shape[0] != info.num_samples)
          fail("dataset {}/obs: {} has {} rows, actions has {}", where, key,
               shape.empty() ? 0 : shape[0], info.num_samples);
        info.obs_shapes[key] = shape;
      }
    }
    infos_[name] = std::move(info);
  }
  for (const char* m : {"train", "valid"})
    if (has_mask(m))
      for (const auto& d : mask(m))
        if (!infos_.count(d))
          fail("dataset {}, group mask: mask/{} names demo '{}' which is not in data/", path_, m,
               d);
}

DatasetReader::~DatasetReader() {
  if (file_ >= 0) H5Fclose(file_);
}

const DemoInfo& DatasetReader::info(const std::string& demo) const {
  auto it = infos_.find(demo);
  if (it == infos_.end()) fail("dataset {}: no demo '{}' in group data", path_, demo);
  return it->second;
}

bool DatasetReader::has_mask(const std::string& name) const {
  return exists(file_, "mask/" + name);
}

std::vector<std::string> DatasetReader::mask(const std::string& name) const {
  const std::string where = path_ + ", group mask";
  if (!has_mask(name)) fail("dataset {}: no mask/{}", where, name);
  Hid ds(H5Dopen2(file_, ("mask/" + name).c_str(), H5P_DEFAULT), H5Dclose);
  Hid type(H5Dget_type(ds.get()), H5Tclose);
  if (H5Tget_class(type.get()) != H5T_STRING)
    fail("dataset {}: mask/{} is not strings", where, name);
  auto shape = dataset_shape(ds.get(), where, "mask/" + name);
  if (shape.size() > 1)
    fail("dataset {}: mask/{} has rank {}, expected a list of demo names", where, name,
         shape.size());
  const size_t n = shape.empty() ? 1 : shape[0];
  if (n > infos_.size())
    fail("dataset {}: mask/{} names {} demos, the file has {}", where, name, n, infos_.size());
  std::vector<std::string> out;
  if (H5Tis_variable_str(type.get()) > 0) {
    Hid mem(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get()));  // h5py writes UTF-8
    std::vector<char*> ptrs(n, nullptr);
    if (n && H5Dread(ds.get(), mem.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data()) < 0)
      fail("dataset {}: cannot read mask/{}: {}", where, name, hdf5_error());
    for (auto* p : ptrs) out.emplace_back(p ? p : "");
    Hid space(H5Dget_space(ds.get()), H5Sclose);
    if (n) H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, ptrs.data());
  } else {
    // The string length is the file's claim, as extents are: bounded before it sizes a buffer
    // (found by fuzzing: a mask of 128 MiB strings in a file of kilobytes).
    const size_t len = H5Tget_size(type.get());
    if (len == 0 || len > kMaxStringBytes)
      fail("dataset {}: mask/{} holds strings of {} bytes (at most {})", where, name, len,
           kMaxStringBytes);
    std::vector<char> buf(len * n);
    if (n && H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
      fail("dataset {}: cannot read mask/{}: {}", where, name, hdf5_error());
    for (size_t i = 0; i < n; ++i)
      out.emplace_back(buf.data() + i * len, strnlen(buf.data() + i * len, len));
  }
  return out;
}

std::string DatasetReader::env_args() const {
  std::string s;
  if (exists(file_, "data")) {
    Hid data(H5Gopen2(file_, "data", H5P_DEFAULT), H5Gclose);
    if (read_string_attr(data.get(), "env_args", &s, path_ + ", group data")) return s;
  }
  if (read_string_attr(file_, "env_args", &s, path_)) return s;
  return "";
}

namespace {
Array read_array(hid_t loc, const std::string& name, const std::string& where) {
  Hid ds(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) fail("dataset {}: cannot open {}: {}", where, name, hdf5_error());
  Array a;
  a.shape = dataset_shape(ds.get(), where, name);
  const size_t n = element_count(a.shape, memory_element_size(ds.get()), where, name);
  Hid type(H5Dget_type(ds.get()), H5Tclose);
  const auto cls = H5Tget_class(type.get());
  herr_t rc;
  if (is_uint8(type.get())) {
    a.dtype = Array::Dtype::kUint8;
    a.u8.resize(n);
    rc = n ? H5Dread(ds.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.u8.data()) : 0;
  } else if (cls == H5T_INTEGER || cls == H5T_FLOAT) {
    a.dtype = cls == H5T_FLOAT && H5Tget_size(type.get()) == 4 ? Array::Dtype::kFloat32
                                                               : Array::Dtype::kFloat64;
    a.f.resize(n);
    rc = n ? H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, a.f.data()) : 0;
  } else {
    fail("dataset {}: {} is neither numeric nor uint8", where, name);
  }
  if (rc < 0)
    fail("dataset {}: reading {} failed (truncated file?): {}", where, name, hdf5_error());
  return a;
}
}  // namespace

namespace {
void read_demo_attributes(hid_t g, Demo* d, const std::string& where) {
  read_string_attr(g, "task", &d->task, where);
  read_string_attr(g, "strategy", &d->strategy, where);
  int64_t v;
  if (read_int_attr(g, "seed", &v, where)) d->seed = v;
  if (read_int_attr(g, "task_id", &v, where)) {
    if (v < -1 || v > std::numeric_limits<int>::max())
      fail("dataset {}: attribute task_id = {} is not a task id", where, v);
    d->task_id = static_cast<int>(v);
  }
}
}  // namespace

Demo DatasetReader::attributes(const std::string& demo) const {
  info(demo);  // a known demo, or an error naming it
  Hid g(H5Gopen2(file_, ("data/" + demo).c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) fail("dataset {}, group data/{}: cannot open: {}", path_, demo, hdf5_error());
  Demo d;
  d.name = demo;
  read_demo_attributes(g.get(), &d, path_ + ", group data/" + demo);
  return d;
}

Demo DatasetReader::read(const std::string& demo, const std::vector<std::string>& obs_keys) const {
  std::vector<std::string> keys = obs_keys;
  if (keys.empty())
    for (const auto& kv : info(demo).obs_shapes) keys.push_back(kv.first);
  return read_keys(demo, keys);
}

void DatasetReader::read_everything(bool whole) const {
  env_args();
  for (const char* m : {"train", "valid"})
    if (has_mask(m)) mask(m);
  for (const auto& d : demo_names_) {
    // Low-dim arrays whole. Of an image array, whole: the array entire up to kCheckSlabBytes,
    // above that every row in slabs of that size (the checking child's memory stays within
    // the check's memory limit however long the demo); otherwise its first and last row (its chunk
    // index, filter pipeline and both ends of its extent) rather than gigabytes of frames.
    std::vector<std::string> entire, images;
    for (const auto& [key, shape] : info(d).obs_shapes) {
      Hid ds(H5Dopen2(file_, ("data/" + d + "/obs/" + key).c_str(), H5P_DEFAULT), H5Dclose);
      Hid type(ds.ok() ? H5Dget_type(ds.get()) : -1, H5Tclose);
      const bool image = type.ok() && is_uint8(type.get());
      const bool small = shape.empty() || shape[0] * Array::row_size(shape) <= kCheckSlabBytes;
      (!image || (whole && small) ? entire : images).push_back(key);
    }
    read_keys(d, entire);
    for (const auto& key : images) {
      const auto& shape = info(d).obs_shapes.at(key);
      const size_t rows = shape[0];
      if (rows == 0) continue;
      if (!whole) {
        read_rows_u8(d, key, 0, 1);
        read_rows_u8(d, key, rows - 1, 1);
        continue;
      }
      const size_t slab =
          std::max<size_t>(1, kCheckSlabBytes / std::max<size_t>(Array::row_size(shape), 1));
      for (size_t r = 0; r < rows; r += slab) read_rows_u8(d, key, r, std::min(slab, rows - r));
    }
  }
}

Demo DatasetReader::read_keys(const std::string& demo, const std::vector<std::string>& keys) const {
  const DemoInfo& inf = info(demo);
  const std::string where = path_ + ", group data/" + demo;
  Hid g(H5Gopen2(file_, ("data/" + demo).c_str(), H5P_DEFAULT), H5Gclose);
  if (!g.ok()) fail("dataset {}: cannot open: {}", where, hdf5_error());
  Demo d;
  d.name = demo;
  read_demo_attributes(g.get(), &d, where);
  d.actions = read_array(g.get(), "actions", where);
  for (const char* key : {"rewards", "dones", "states"}) {
    if (!exists(g.get(), key)) continue;
    Array a = read_array(g.get(), key, where);
    if (std::string(key) == "rewards")
      d.rewards = std::move(a);
    else if (std::string(key) == "dones")
      d.dones = std::move(a);
    else
      d.states = std::move(a);
  }
  if (!keys.empty()) {
    if (!exists(g.get(), "obs")) fail("dataset {}: no obs group (wanted obs/{})", where, keys[0]);
    Hid obs(H5Gopen2(g.get(), "obs", H5P_DEFAULT), H5Gclose);
    for (const auto& k : keys) {
      if (!inf.obs_shapes.count(k)) {
        std::string known;
        for (const auto& kv : inf.obs_shapes) known += " " + kv.first;
        fail("dataset {}: no obs/{} (has:{})", where, k, known);
      }
      d.obs.emplace_back(k, read_array(obs.get(), k, where + "/obs"));
    }
  }
  return d;
}

std::vector<uint8_t> DatasetReader::read_rows_u8(const std::string& demo, const std::string& key,
                                                 size_t first, size_t count) const {
  const DemoInfo& inf = info(demo);
  const std::string where = path_ + ", group data/" + demo + "/obs";
  auto shape_it = inf.obs_shapes.find(key);
  if (shape_it == inf.obs_shapes.end()) fail("dataset {}: no obs/{}", where, key);
  const auto& shape = shape_it->second;
  if (count == 0 || first > shape[0] || count > shape[0] - first)
    fail("dataset {}: rows [{}, {}) of {} are outside its {} rows", where, first, first + count,
         key, shape[0]);
  Hid ds(H5Dopen2(file_, ("data/" + demo + "/obs/" + key).c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) fail("dataset {}: cannot open {}: {}", where, key, hdf5_error());
  Hid type(H5Dget_type(ds.get()), H5Tclose);
  if (!is_uint8(type.get())) fail("dataset {}: {} is not uint8", where, key);
  size_t row = 1;
  for (size_t i = 1; i < shape.size(); ++i) row *= shape[i];  // bounded by the open's check
  std::vector<hsize_t> start(shape.size(), 0), extent(shape.begin(), shape.end());
  start[0] = first;
  extent[0] = count;
  Hid file_space(H5Dget_space(ds.get()), H5Sclose);
  Hid mem_space(H5Screate_simple(static_cast<int>(extent.size()), extent.data(), nullptr),
                H5Sclose);
  if (!file_space.ok() || !mem_space.ok() ||
      H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, extent.data(),
                          nullptr) < 0)
    fail("dataset {}: cannot select rows of {}: {}", where, key, hdf5_error());
  std::vector<uint8_t> out(row * count);
  if (H5Dread(ds.get(), H5T_NATIVE_UINT8, mem_space.get(), file_space.get(), H5P_DEFAULT,
              out.data()) < 0)
    fail("dataset {}: reading rows [{}, {}) of {} failed (truncated file?): {}", where, first,
         first + count, key, hdf5_error());
  return out;
}

}  // namespace fdp::data
