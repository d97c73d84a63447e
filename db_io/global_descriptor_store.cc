#include "db_io/global_descriptor_store.h"

#include <cstring>
#include <stdexcept>

#include "db_io/sqlite_handle.h"

namespace cgmatch {

namespace {

std::vector<float> FloatsOf(const std::vector<uint8_t>& blob, const std::string& where) {
  if (blob.size() % sizeof(float) != 0) throw std::runtime_error(where + ": a descriptor blob of odd length");
  std::vector<float> v(blob.size() / sizeof(float));
  if (!v.empty()) std::memcpy(v.data(), blob.data(), blob.size());
  return v;
}

}  // namespace

GlobalDescriptorStore::GlobalDescriptorStore(const std::string& path, const std::string& extractor, Stored stored)
    : path_(path), extractor_(extractor), db_(std::make_unique<SqliteConnection>(path, /*create=*/true)) {
  SqliteTransaction transaction(*db_);
  db_->Execute(
      "CREATE TABLE IF NOT EXISTS cgmatch_global_descriptors (name TEXT PRIMARY KEY NOT NULL, descriptor BLOB NOT NULL);"
      "CREATE TABLE IF NOT EXISTS cgmatch_global_descriptor_model (extractor TEXT NOT NULL, codebook BLOB);"
      "CREATE TABLE IF NOT EXISTS cgmatch_local_descriptors (name TEXT PRIMARY KEY NOT NULL, descriptors BLOB NOT NULL);");
  if (stored == Stored::kReplace) {
    db_->Execute("DELETE FROM cgmatch_global_descriptors; DELETE FROM cgmatch_global_descriptor_model;"
                 "DELETE FROM cgmatch_local_descriptors;");
  }
  SqliteStatement read(*db_, "SELECT extractor FROM cgmatch_global_descriptor_model;");
  if (read.Step()) {
    const std::string existing = read.ColumnText(0);
    if (existing != extractor_) {
      throw std::runtime_error(path_ + ": its global descriptors come from another extractor (" + existing +
                               "), not " + extractor_ + "; give --overwrite to compute them again");
    }
  } else {
    SqliteStatement insert(*db_, "INSERT INTO cgmatch_global_descriptor_model (extractor) VALUES (?1);");
    insert.BindText(1, extractor_);
    insert.Step();
  }
  transaction.Commit();
}

GlobalDescriptorStore::~GlobalDescriptorStore() = default;

std::set<std::string> GlobalDescriptorStore::Names() const {
  std::set<std::string> names;
  SqliteStatement read(*db_, "SELECT name FROM cgmatch_global_descriptors;");
  while (read.Step()) names.insert(read.ColumnText(0));
  return names;
}

std::vector<std::vector<float>> GlobalDescriptorStore::Read(const std::vector<std::string>& names) const {
  std::vector<std::vector<float>> out;
  out.reserve(names.size());
  SqliteStatement read(*db_, "SELECT descriptor FROM cgmatch_global_descriptors WHERE name = ?1;");
  for (const auto& name : names) {
    read.Reset();
    read.BindText(1, name);
    if (!read.Step()) throw std::runtime_error(path_ + ": no global descriptor for image '" + name + "'");
    out.push_back(FloatsOf(read.ColumnBlob(0), path_));
  }
  return out;
}

void GlobalDescriptorStore::Write(const std::vector<std::pair<std::string, std::vector<float>>>& descriptors) {
  SqliteTransaction transaction(*db_);
  size_t dim = 0;
  {
    SqliteStatement any(*db_, "SELECT length(descriptor) FROM cgmatch_global_descriptors LIMIT 1;");
    if (any.Step()) dim = static_cast<size_t>(any.ColumnInt64(0)) / sizeof(float);
  }
  {
    SqliteStatement insert(*db_, "INSERT OR REPLACE INTO cgmatch_global_descriptors (name, descriptor) VALUES (?1, ?2);");
    for (const auto& [name, d] : descriptors) {
      if (d.empty() || (dim != 0 && d.size() != dim)) {
        throw std::invalid_argument(path_ + ": descriptor of '" + name + "' has " + std::to_string(d.size()) +
                                    " dimensions, the store's have " + std::to_string(dim));
      }
      dim = d.size();
      insert.Reset();
      insert.BindText(1, name);
      insert.BindBlob(2, d.data(), d.size() * sizeof(float));
      insert.Step();
    }
  }
  transaction.Commit();
}

std::set<std::string> GlobalDescriptorStore::LocalNames() const {
  std::set<std::string> names;
  SqliteStatement read(*db_, "SELECT name FROM cgmatch_local_descriptors;");
  while (read.Step()) names.insert(read.ColumnText(0));
  return names;
}

std::vector<uint8_t> GlobalDescriptorStore::ReadLocal(const std::string& name) const {
  SqliteStatement read(*db_, "SELECT descriptors FROM cgmatch_local_descriptors WHERE name = ?1;");
  read.BindText(1, name);
  if (!read.Step()) throw std::runtime_error(path_ + ": no local descriptors for image '" + name + "'");
  return read.ColumnBlob(0);
}

void GlobalDescriptorStore::WriteLocal(const std::vector<std::pair<std::string, std::vector<uint8_t>>>& blobs) {
  SqliteTransaction transaction(*db_);
  {
    SqliteStatement insert(*db_, "INSERT OR REPLACE INTO cgmatch_local_descriptors (name, descriptors) VALUES (?1, ?2);");
    for (const auto& [name, blob] : blobs) {
      insert.Reset();
      insert.BindText(1, name);
      insert.BindBlob(2, blob.data(), blob.size());
      insert.Step();
    }
  }
  transaction.Commit();
}

std::optional<std::vector<float>> GlobalDescriptorStore::ReadCodebook() const {
  SqliteStatement read(*db_, "SELECT codebook FROM cgmatch_global_descriptor_model;");
  if (!read.Step() || read.ColumnIsNull(0)) return std::nullopt;
  return FloatsOf(read.ColumnBlob(0), path_);
}

void GlobalDescriptorStore::WriteCodebook(const std::vector<float>& words) {
  SqliteTransaction transaction(*db_);
  {
    SqliteStatement update(*db_, "UPDATE cgmatch_global_descriptor_model SET codebook = ?1;");
    update.BindBlob(1, words.data(), words.size() * sizeof(float));
    update.Step();
  }
  transaction.Commit();
}

}  // namespace cgmatch
