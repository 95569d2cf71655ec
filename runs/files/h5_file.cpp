#include "h5_file.h"

#include <stdexcept>

namespace demcal {

namespace {
void Check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error("HDF5: " + what);
}
}  // namespace

H5File::H5File(const std::string& path, Mode mode) : path_(path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // we report errors ourselves
  file_ = mode == kCreate
              ? H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT)
              : H5Fopen(path.c_str(), mode == kRead ? H5F_ACC_RDONLY : H5F_ACC_RDWR, H5P_DEFAULT);
  if (file_ < 0)
    throw std::runtime_error("cannot " + std::string(mode == kCreate ? "create" : "open") +
                             " HDF5 file '" + path + "'");
}

H5File::~H5File() {
  if (file_ >= 0) H5Fclose(file_);
}

void H5File::Group(const std::string& path) {
  if (Exists(path)) return;
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t g = H5Gcreate2(file_, path.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Pclose(lcpl);
  if (g < 0) throw std::runtime_error("HDF5: cannot create group " + path + " in " + path_);
  H5Gclose(g);
}

void H5File::WriteRaw(const std::string& path, hid_t type, size_t n, const void* data) {
  const size_t slash = path.rfind('/');
  if (slash != std::string::npos && slash > 0) Group(path.substr(0, slash));
  hsize_t dims[1] = {static_cast<hsize_t>(n)};
  hid_t space = H5Screate_simple(1, dims, nullptr);
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t set = H5Dcreate2(file_, path.c_str(), type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Pclose(lcpl);
  if (set < 0) {
    H5Sclose(space);
    throw std::runtime_error("HDF5: cannot create dataset " + path + " in " + path_);
  }
  if (n > 0) Check(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write " + path);
  H5Dclose(set);
  H5Sclose(space);
}

void H5File::Write(const std::string& p, const std::vector<double>& v) {
  WriteRaw(p, H5T_NATIVE_DOUBLE, v.size(), v.data());
}
void H5File::Write(const std::string& p, const std::vector<uint32_t>& v) {
  WriteRaw(p, H5T_NATIVE_UINT32, v.size(), v.data());
}
void H5File::Write(const std::string& p, const std::vector<uint8_t>& v) {
  WriteRaw(p, H5T_NATIVE_UINT8, v.size(), v.data());
}
void H5File::Write(const std::string& p, const std::vector<uint64_t>& v) {
  WriteRaw(p, H5T_NATIVE_UINT64, v.size(), v.data());
}

void H5File::Attribute(const std::string& object, const std::string& name,
                       const std::string& value) {
  hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate_by_name(file_, object.c_str(), name.c_str(), type, space, H5P_DEFAULT,
                              H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error("HDF5: cannot create attribute " + name);
  Check(H5Awrite(a, type, value.c_str()), "write attribute " + name);
  H5Aclose(a);
  H5Sclose(space);
  H5Tclose(type);
}

void H5File::Attribute(const std::string& object, const std::string& name, double value) {
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate_by_name(file_, object.c_str(), name.c_str(), H5T_NATIVE_DOUBLE, space,
                              H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error("HDF5: cannot create attribute " + name);
  Check(H5Awrite(a, H5T_NATIVE_DOUBLE, &value), "write attribute " + name);
  H5Aclose(a);
  H5Sclose(space);
}

bool H5File::Exists(const std::string& path) const {
  // Check each level: H5Lexists fails on a missing intermediate group.
  size_t pos = 0;
  while (true) {
    pos = path.find('/', pos + 1);
    const std::string part = path.substr(0, pos);
    if (!part.empty() && part != "/" && H5Lexists(file_, part.c_str(), H5P_DEFAULT) <= 0)
      return false;
    if (pos == std::string::npos) return true;
  }
}

std::vector<double> H5File::ReadDoubles(const std::string& path) const {
  hid_t set = H5Dopen2(file_, path.c_str(), H5P_DEFAULT);
  if (set < 0) throw std::runtime_error("HDF5: no dataset " + path + " in " + path_);
  hid_t space = H5Dget_space(set);
  hsize_t n = static_cast<hsize_t>(H5Sget_simple_extent_npoints(space));
  std::vector<double> v(n);
  if (n > 0)
    Check(H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "read " + path);
  H5Sclose(space);
  H5Dclose(set);
  return v;
}

std::string H5File::ReadStringAttribute(const std::string& object, const std::string& name) const {
  hid_t a = H5Aopen_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error("HDF5: no attribute " + name + " in " + path_);
  hid_t type = H5Aget_type(a);
  const size_t size = H5Tget_size(type);
  std::string s(size, '\0');
  hid_t mem = H5Tcopy(H5T_C_S1);
  H5Tset_size(mem, size);
  Check(H5Aread(a, mem, s.data()), "read attribute " + name);
  H5Tclose(mem);
  H5Tclose(type);
  H5Aclose(a);
  s.resize(s.find('\0') == std::string::npos ? s.size() : s.find('\0'));
  return s;
}

double H5File::ReadDoubleAttribute(const std::string& object, const std::string& name) const {
  hid_t a = H5Aopen_by_name(file_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error("HDF5: no attribute " + name + " in " + path_);
  double v = 0;
  Check(H5Aread(a, H5T_NATIVE_DOUBLE, &v), "read attribute " + name);
  H5Aclose(a);
  return v;
}

}  // namespace demcal
