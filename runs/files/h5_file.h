// A thin RAII layer over the HDF5 C API: write and read 1-D datasets and
// string attributes in groups. Only what demcal's files need.
#pragma once
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace demcal {

class H5File {
 public:
  enum Mode { kCreate, kRead, kAppend };  // kAppend: read and write an existing file
  H5File(const std::string& path, Mode mode);
  ~H5File();
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;

  // Creates the group (and parents) if missing.
  void Group(const std::string& path);
  void Write(const std::string& path, const std::vector<double>& v);
  void Write(const std::string& path, const std::vector<uint32_t>& v);
  void Write(const std::string& path, const std::vector<uint8_t>& v);
  void Write(const std::string& path, const std::vector<uint64_t>& v);
  void Attribute(const std::string& object, const std::string& name, const std::string& value);
  void Attribute(const std::string& object, const std::string& name, double value);

  bool Exists(const std::string& path) const;
  std::vector<double> ReadDoubles(const std::string& path) const;
  std::string ReadStringAttribute(const std::string& object, const std::string& name) const;
  double ReadDoubleAttribute(const std::string& object, const std::string& name) const;

 private:
  void WriteRaw(const std::string& path, hid_t type, size_t n, const void* data);
  hid_t file_ = -1;
  std::string path_;
};

}  // namespace demcal
