// Test helper: checks that a CSV and/or NPY export of qd-archive holds exactly the archive
// of a checkpoint: one row per filled cell, ascending cells, every value bit for bit.
//   qd-archive-check CHECKPOINT [--csv FILE] [--npy FILE]
// Prints "ok: ..." and exits 0, or names the first difference and exits 1.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "master/run/checkpoint.h"

using namespace qdfleet;

namespace {

struct Expected {
  std::map<uint32_t, size_t> row_of_cell;  // cell -> index in the checkpoint's filled order
  const checkpoint::Archive* a;
  size_t ddim, gdim;
};

[[noreturn]] void fail(const std::string& what) { throw std::runtime_error(what); }

// Row `r` of an export (cells ascending), as doubles.
void check_row(const Expected& e, size_t r, const std::vector<double>& v, bool genotypes,
               uint32_t* previous_cell) {
  const size_t want = 2 + e.ddim + (genotypes ? e.gdim : 0);
  if (v.size() != want) fail("row " + std::to_string(r) + ": " + std::to_string(v.size()) + " values, want " + std::to_string(want));
  const uint32_t cell = static_cast<uint32_t>(v[0]);
  if (static_cast<double>(cell) != v[0]) fail("row " + std::to_string(r) + ": cell is not an integer");
  if (r > 0 && cell <= *previous_cell) fail("row " + std::to_string(r) + ": cells not ascending");
  *previous_cell = cell;
  const auto it = e.row_of_cell.find(cell);
  if (it == e.row_of_cell.end()) fail("row " + std::to_string(r) + ": cell " + std::to_string(cell) + " is not filled");
  const size_t i = it->second;
  const double fitness = e.a->fitness(static_cast<int>(i));
  if (std::memcmp(&v[1], &fitness, sizeof(double)) != 0)
    fail("cell " + std::to_string(cell) + ": fitness differs");
  for (size_t k = 0; k < e.ddim; ++k)
    if (v[2 + k] != e.a->descriptors(static_cast<int>(i * e.ddim + k)))
      fail("cell " + std::to_string(cell) + ": descriptor " + std::to_string(k) + " differs");
  if (genotypes)
    for (size_t k = 0; k < e.gdim; ++k)
      if (static_cast<float>(v[2 + e.ddim + k]) != e.a->genotypes(static_cast<int>(i * e.gdim + k)))
        fail("cell " + std::to_string(cell) + ": genotype " + std::to_string(k) + " differs");
}

void check_csv(const Expected& e, const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("cannot open " + path);
  std::string line;
  std::getline(in, line);
  std::string header = "cell,fitness";
  for (size_t k = 0; k < e.ddim; ++k) header += ",descriptor_" + std::to_string(k);
  bool genotypes = false;
  if (line != header) {
    for (size_t k = 0; k < e.gdim; ++k) header += ",genotype_" + std::to_string(k);
    if (line != header) fail(path + ": unexpected header '" + line + "'");
    genotypes = true;
  }
  size_t r = 0;
  uint32_t prev = 0;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) {
      char* end = nullptr;
      v.push_back(std::strtod(f.c_str(), &end));
      if (f.empty() || *end != '\0') fail(path + ": row " + std::to_string(r) + ": bad number '" + f + "'");
    }
    check_row(e, r++, v, genotypes, &prev);
  }
  if (r != e.row_of_cell.size()) fail(path + ": " + std::to_string(r) + " rows, want " + std::to_string(e.row_of_cell.size()));
  std::printf("ok: %s: %zu rows%s\n", path.c_str(), r, genotypes ? " with genotypes" : "");
}

void check_npy(const Expected& e, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("cannot open " + path);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 10 || bytes.compare(0, 6, "\x93NUMPY") != 0) fail(path + ": no NPY magic");
  if (bytes[6] != 1 || bytes[7] != 0) fail(path + ": not NPY version 1.0");
  const size_t hlen = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  if ((10 + hlen) % 64 != 0) fail(path + ": header not 64-byte aligned");
  const std::string header = bytes.substr(10, hlen);
  if (header.find("'descr': '<f8'") == std::string::npos || header.find("'fortran_order': False") == std::string::npos)
    fail(path + ": unexpected header " + header);
  size_t rows = 0, cols = 0;
  const size_t s = header.find("'shape': (");
  if (s == std::string::npos || std::sscanf(header.c_str() + s, "'shape': (%zu, %zu)", &rows, &cols) != 2)
    fail(path + ": no 2-D shape in " + header);
  if (bytes.size() != 10 + hlen + rows * cols * 8) fail(path + ": data size does not match the shape");
  if (rows != e.row_of_cell.size()) fail(path + ": " + std::to_string(rows) + " rows, want " + std::to_string(e.row_of_cell.size()));
  const bool genotypes = cols == 2 + e.ddim + e.gdim;
  if (!genotypes && cols != 2 + e.ddim) fail(path + ": " + std::to_string(cols) + " columns");
  uint32_t prev = 0;
  const unsigned char* p = reinterpret_cast<const unsigned char*>(bytes.data()) + 10 + hlen;
  for (size_t r = 0; r < rows; ++r) {
    std::vector<double> v(cols);
    for (size_t c = 0; c < cols; ++c, p += 8) {
      uint64_t bits = 0;
      for (int b = 7; b >= 0; --b) bits = (bits << 8) | p[b];
      std::memcpy(&v[c], &bits, 8);
    }
    check_row(e, r, v, genotypes, &prev);
  }
  std::printf("ok: %s: %zu x %zu%s\n", path.c_str(), rows, cols, genotypes ? " with genotypes" : "");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || argc % 2 != 0) {
    std::fprintf(stderr, "usage: qd-archive-check CHECKPOINT [--csv FILE] [--npy FILE]\n");
    return 2;
  }
  try {
    const checkpoint::Checkpoint cp = read_checkpoint(argv[1]);
    Expected e;
    e.a = &cp.archive();
    e.ddim = cp.archive().descriptor_dim();
    e.gdim = cp.archive().genotype_dim();
    for (int i = 0; i < cp.archive().filled_cells_size(); ++i) e.row_of_cell[cp.archive().filled_cells(i)] = static_cast<size_t>(i);
    for (int i = 2; i + 1 < argc; i += 2) {
      if (std::strcmp(argv[i], "--csv") == 0) check_csv(e, argv[i + 1]);
      else if (std::strcmp(argv[i], "--npy") == 0) check_npy(e, argv[i + 1]);
      else fail(std::string("unknown option ") + argv[i]);
    }
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "qd-archive-check: %s\n", ex.what());
    return 1;
  }
  return 0;
}
