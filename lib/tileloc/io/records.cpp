#include "tileloc/io/records.hpp"

#include <unistd.h>

#include <cmath>
#include <iostream>
#include <random>
#include <sstream>

#include "tileloc/core/errors.hpp"
#include "tileloc/core/signals.hpp"

namespace tileloc {
namespace fs = std::filesystem;

RecordReader::RecordReader(std::istream& in, std::string name, fs::path base_dir)
    : in_(&in), base_dir_(std::move(base_dir)) {
  where_.file = std::move(name);
}

std::unique_ptr<RecordReader> RecordReader::open(const std::string& path, const std::string& root) {
  if (path == "-") {
    auto r = std::make_unique<RecordReader>(std::cin, "<stdin>", root.empty() ? fs::current_path() : fs::path(root));
    return r;
  }
  auto f = std::make_unique<std::ifstream>(path);
  if (!*f) throw IoError(path + ": cannot open for reading");
  fs::path base = root.empty() ? fs::absolute(fs::path(path)).parent_path() : fs::path(root);
  auto r = std::make_unique<RecordReader>(*f, path, base);
  r->owned_ = std::move(f);
  return r;
}

void check_version(const Json& rec, const Where& w) {
  auto it = rec.find("version");
  if (it == rec.end()) return;
  if (!it->is_number_integer()) throw InputError(w.file, w.line, "version", "must be an integer");
  const auto v = it->get<long long>();
  if (v != kRecordVersion)
    throw InputError(w.file, w.line, "version",
                     "unsupported record format version " + std::to_string(v) + " (this build reads " +
                         std::to_string(kRecordVersion) + ")");
}

std::string json_nesting_error(std::string_view text) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        return "nested deeper than " + std::to_string(kMaxJsonDepth) + " arrays or objects";
    } else if (c == ']' || c == '}') --depth;
  }
  return "";
}

bool RecordReader::next(Json& rec) {
  std::string line;
  while (std::getline(*in_, line)) {
    ++where_.line;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    bool blank = true;
    for (char c : line)
      if (!std::isspace(static_cast<unsigned char>(c))) { blank = false; break; }
    if (blank) continue;
    if (const std::string deep = json_nesting_error(line); !deep.empty())
      throw InputError(where_.file, where_.line, "", "malformed JSON: " + deep);
    try {
      rec = Json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      // Parse errors and number overflow (1e999); nlohmann's messages start with
      // "[json.exception.parse_error.101] ": keep the rest.
      std::string msg = e.what();
      if (auto p = msg.find("] "); p != std::string::npos) msg = msg.substr(p + 2);
      throw InputError(where_.file, where_.line, "", "malformed JSON: " + msg);
    }
    if (!rec.is_object()) throw InputError(where_.file, where_.line, "", "a record must be a JSON object");
    check_version(rec, where_);
    return true;
  }
  if (in_->bad()) throw IoError(where_.file + ": read error");
  return false;
}

std::vector<Json> RecordReader::read_all() {
  std::vector<Json> out;
  Json r;
  while (next(r)) out.push_back(std::move(r));
  return out;
}

fs::path RecordReader::resolve(const std::string& p) const {
  fs::path q(p);
  if (q.is_absolute()) return q;
  return base_dir_ / q;
}

const Json* find_field(const Json& rec, std::string_view path) {
  const Json* cur = &rec;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    const std::string key(path.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
    if (!cur->is_object()) return nullptr;
    auto it = cur->find(key);
    if (it == cur->end()) return nullptr;
    cur = &*it;
    if (dot == std::string_view::npos) return cur;
    start = dot + 1;
  }
}

bool has_field(const Json& rec, std::string_view path) { return find_field(rec, path) != nullptr; }

void throw_field_error(const Where& w, std::string_view path, const std::string& what) {
  throw InputError(w.file, w.line, std::string(path), what);
}

namespace {
const Json& need(const Json& rec, std::string_view path, const Where& w) {
  const Json* f = find_field(rec, path);
  if (!f || f->is_null()) throw_field_error(w, path, "missing");
  return *f;
}
double as_finite(const Json& v, std::string_view path, const Where& w) {
  if (!v.is_number()) throw_field_error(w, path, std::string("expected a number, got ") + v.type_name());
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw_field_error(w, path, "not a finite number");
  return d;
}
}  // namespace

double require_number(const Json& rec, std::string_view path, const Where& w) {
  return as_finite(need(rec, path, w), path, w);
}

std::optional<double> optional_number(const Json& rec, std::string_view path, const Where& w) {
  const Json* f = find_field(rec, path);
  if (!f || f->is_null()) return std::nullopt;
  return as_finite(*f, path, w);
}

long long require_int(const Json& rec, std::string_view path, const Where& w) {
  const Json& v = need(rec, path, w);
  if (v.is_number_integer()) return v.get<long long>();
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 9e15) return static_cast<long long>(d);
  }
  throw_field_error(w, path, std::string("expected an integer, got ") + v.type_name());
}

std::string require_string(const Json& rec, std::string_view path, const Where& w) {
  const Json& v = need(rec, path, w);
  if (!v.is_string()) throw_field_error(w, path, std::string("expected a string, got ") + v.type_name());
  std::string s = v.get<std::string>();
  // A path cut at the NUL would open another file; no field of the format holds one.
  if (s.find('\0') != std::string::npos) throw_field_error(w, path, "contains a NUL character (\\u0000)");
  return s;
}

bool require_bool(const Json& rec, std::string_view path, const Where& w) {
  const Json& v = need(rec, path, w);
  if (!v.is_boolean()) throw_field_error(w, path, std::string("expected true or false, got ") + v.type_name());
  return v.get<bool>();
}

const Json& require_object(const Json& rec, std::string_view path, const Where& w) {
  const Json& v = need(rec, path, w);
  if (!v.is_object()) throw_field_error(w, path, std::string("expected an object, got ") + v.type_name());
  return v;
}

std::vector<double> require_number_array(const Json& rec, std::string_view path, const Where& w) {
  const Json& v = need(rec, path, w);
  if (!v.is_array()) throw_field_error(w, path, std::string("expected an array, got ") + v.type_name());
  std::vector<double> out;
  out.reserve(v.size());
  for (size_t i = 0; i < v.size(); ++i)
    out.push_back(as_finite(v[i], std::string(path) + "[" + std::to_string(i) + "]", w));
  return out;
}

FrameId require_frame_id(const Json& rec, const Where& w) {
  FrameId id;
  id.frame = require_int(rec, "frame", w);
  if (id.frame < 0) throw_field_error(w, "frame", "must be >= 0");
  id.t = require_number(rec, "t", w);
  return id;
}

void FrameNumbers::check(long long frame, const Where& w) {
  const auto [it, fresh] = seen_.emplace(frame, w.line);
  if (!fresh)
    throw_field_error(w, "frame", "frame " + std::to_string(frame) + " appears twice (first at line " +
                                      std::to_string(it->second) + "); files are named by frame number");
}

namespace {
void check_stream(const std::ostream& out, const std::string& name) {
  if (!out) throw IoError(name + ": write failed (closed pipe or full disk?)");
}
}  // namespace

void RecordWriter::write(const Json& rec) {
  (*out_) << rec.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << '\n';
  out_->flush();
  check_stream(*out_, name_);
  ++count_;
}

void write_stdout(const std::string& text) {
  std::cout << text;
  std::cout.flush();
  check_stream(std::cout, "standard output");
}

AtomicFile::AtomicFile(fs::path final_path, std::ios::openmode mode) : final_(std::move(final_path)) {
  // A device or FIFO (-o /dev/null, a named pipe) is written directly: renaming a temporary
  // over it would replace the device node with a regular file.
  std::error_code sec;
  const auto st = fs::status(final_, sec);
  if (!sec && fs::exists(st) && !fs::is_regular_file(st) && !fs::is_directory(st)) {
    out_.open(final_, mode | std::ios::out);
    if (!out_) throw IoError(final_.string() + ": cannot open for writing");
    return;  // temp_ stays empty: commit() does not rename
  }
  std::random_device rd;
  const fs::path dir = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
  temp_ = dir / ("." + final_.filename().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                 std::to_string(rd() % 1000000));
  temp_slot_ = register_temp_file(temp_.c_str());  // a signal ending the process removes it
  out_.open(temp_, mode | std::ios::out | std::ios::trunc);
  if (!out_) {
    unregister_temp_file(temp_slot_);
    throw IoError(final_.string() + ": cannot create (directory missing or not writable?)");
  }
}

AtomicFile::~AtomicFile() {
  if (!committed_ && !temp_.empty()) {
    out_.close();
    std::error_code ec;
    fs::remove(temp_, ec);
  }
  unregister_temp_file(temp_slot_);
}

void AtomicFile::commit() {
  out_.flush();
  if (!out_) throw IoError(final_.string() + ": write failed (disk full?)");
  out_.close();
  if (out_.fail()) throw IoError(final_.string() + ": write failed on close (disk full?)");
  if (temp_.empty()) {  // written in place (device or FIFO)
    committed_ = true;
    return;
  }
  std::error_code ec;
  fs::rename(temp_, final_, ec);
  if (ec) throw IoError(final_.string() + ": cannot rename into place: " + ec.message());
  committed_ = true;
  unregister_temp_file(temp_slot_);
  temp_slot_ = -1;
}

RecordOutput::RecordOutput(const std::string& path) {
  if (path.empty() || path == "-") {
    writer_ = std::make_unique<RecordWriter>(std::cout);
  } else {
    file_ = std::make_unique<AtomicFile>(path);
    writer_ = std::make_unique<RecordWriter>(file_->stream(), path);
  }
}

void RecordOutput::commit() {
  if (file_) file_->commit();
}

void write_text_file(const fs::path& path, const std::string& text) {
  AtomicFile f(path, std::ios::binary);
  f.stream() << text;
  f.commit();
}

void write_json_file(const fs::path& path, const Json& doc) { write_text_file(path, doc.dump(2) + "\n"); }

Json read_json_file(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path.string() + ": cannot open for reading");
  std::stringstream ss;
  ss << in.rdbuf();
  if (const std::string deep = json_nesting_error(ss.str()); !deep.empty())
    throw InputError(path.string() + ": malformed JSON: " + deep);
  try {
    return Json::parse(ss.str());
  } catch (const nlohmann::json::exception& e) {
    std::string msg = e.what();
    if (auto p = msg.find("] "); p != std::string::npos) msg = msg.substr(p + 2);
    throw InputError(path.string() + ": malformed JSON: " + msg);
  }
}

}  // namespace tileloc
