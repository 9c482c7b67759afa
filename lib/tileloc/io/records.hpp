#pragma once
// JSON Lines records: the contract between the tools (spec: man/tileloc-records.5).
// One UTF-8 object per line. Each stage adds its own object ("plan", "match", "cred", ...)
// and passes every other field through unchanged; ordered_json keeps field order so that
// pass-through is byte-stable.
#include <filesystem>
#include <fstream>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

namespace tileloc {

using Json = nlohmann::ordered_json;

// The major version of the record format. Writers put "version": kRecordVersion in every record;
// readers accept a record without "version" as the current version and reject any other integer.
inline constexpr int kRecordVersion = 1;

// The deepest nesting of arrays and objects a record or JSON document may have. Records nest a
// few levels; nlohmann's parser, dump and destructor recurse once per level, so a line of 100,000
// brackets would overflow the stack. Deeper input is malformed (exit 3) before it is parsed.
inline constexpr int kMaxJsonDepth = 64;
// "" when text nests at most kMaxJsonDepth levels (brackets inside strings do not count), else why.
std::string json_nesting_error(std::string_view text);

// Where a record came from, for error messages and for resolving relative paths.
struct Where {
  std::string file;  // the file name as the user gave it, or "<stdin>"
  long line = 0;     // 1-based line number
};

// Reads records line by line. Relative paths inside records resolve against base_dir: the
// directory of the file, or the working directory for stdin; --root overrides both.
class RecordReader {
 public:
  RecordReader(std::istream& in, std::string name, std::filesystem::path base_dir);
  // Opens a file, or stdin for "-". Throws IoError if the file cannot be opened.
  static std::unique_ptr<RecordReader> open(const std::string& path, const std::string& root = "");

  // Reads the next non-empty line into rec. Returns false at end of input.
  // Throws InputError (with file and line) for malformed JSON, a non-object or a bad version;
  // the reader stays usable, so a caller with --skip-invalid can go on.
  bool next(Json& rec);
  // Reads all records (errors propagate).
  std::vector<Json> read_all();

  const Where& where() const { return where_; }
  const std::filesystem::path& base_dir() const { return base_dir_; }
  // Resolves a path found in a record: absolute stays, relative joins base_dir.
  std::filesystem::path resolve(const std::string& p) const;

 private:
  std::unique_ptr<std::istream> owned_;
  std::istream* in_;
  std::filesystem::path base_dir_;
  Where where_;
};

// Checks the "version" field of a record (absent = current). Throws InputError.
void check_version(const Json& rec, const Where& w);

// Typed field access with the position in the message ("frames.jsonl:12: match.x: ...").
// Paths are dotted: "match.pose.x". All numbers must be finite.
const Json* find_field(const Json& rec, std::string_view path);
bool has_field(const Json& rec, std::string_view path);
double require_number(const Json& rec, std::string_view path, const Where& w);
std::optional<double> optional_number(const Json& rec, std::string_view path, const Where& w);
long long require_int(const Json& rec, std::string_view path, const Where& w);
std::string require_string(const Json& rec, std::string_view path, const Where& w);
bool require_bool(const Json& rec, std::string_view path, const Where& w);
const Json& require_object(const Json& rec, std::string_view path, const Where& w);
std::vector<double> require_number_array(const Json& rec, std::string_view path, const Where& w);
// A frame record's identity, checked where frame records are read (tileplan, tilematch, tilecred,
// tilecap): "frame" an integer >= 0 and "t" a finite number (tileloc-records(5)). Throws InputError.
struct FrameId {
  long long frame = 0;
  double t = 0;
};
FrameId require_frame_id(const Json& rec, const Where& w);
// Frame numbers name output files (tilecap --out-dir, tileplan --save-plan): a number seen
// before would overwrite the first frame's file. check() throws InputError naming "frame" then.
class FrameNumbers {
 public:
  void check(long long frame, const Where& w);

 private:
  std::unordered_map<long long, long> seen_;  // frame -> line
};
[[noreturn]] void throw_field_error(const Where& w, std::string_view path, const std::string& what);

// Writes one record per line and flushes, so pipes stream record by record.
// A failed write (closed pipe, full disk) throws IoError.
class RecordWriter {
 public:
  // name: what a write error calls the output (a file name, or "standard output").
  explicit RecordWriter(std::ostream& out, std::string name = "standard output")
      : out_(&out), name_(std::move(name)) {}
  void write(const Json& rec);  // throws IoError "NAME: write failed ..."
  long count() const { return count_; }

 private:
  std::ostream* out_;
  std::string name_;
  long count_ = 0;
};

// A file written under a temporary name in the same directory and renamed over the final name
// on commit(), so a failure never leaves a truncated file under the final name. Destroying an
// uncommitted AtomicFile removes the temporary.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path final_path, std::ios::openmode mode = std::ios::out);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  std::ostream& stream() { return out_; }
  void commit();  // throws IoError on any write/flush/rename failure
  const std::filesystem::path& path() const { return final_; }

 private:
  std::filesystem::path final_, temp_;
  std::ofstream out_;
  bool committed_ = false;
  int temp_slot_ = -1;  // signals.hpp: removed if a signal ends the process
};

// Output that is either stdout ("-") or an atomically written file.
class RecordOutput {
 public:
  explicit RecordOutput(const std::string& path);
  RecordWriter& writer() { return *writer_; }
  void write(const Json& rec) { writer_->write(rec); }
  void commit();  // renames the file into place (no-op for stdout)

 private:
  std::unique_ptr<AtomicFile> file_;
  std::unique_ptr<RecordWriter> writer_;
};

// Writes text to standard output and flushes it; throws IoError with RecordWriter's message
// ("standard output: write failed ...") when the stream fails (closed pipe, full disk). For the
// documents and listings some tools print instead of records.
void write_stdout(const std::string& text);

// Writes a small whole file atomically (JSON documents, SVG pictures, reports).
void write_text_file(const std::filesystem::path& path, const std::string& text);
void write_json_file(const std::filesystem::path& path, const Json& doc);
// Reads a JSON document (not JSON Lines). Throws IoError / InputError naming the file.
Json read_json_file(const std::filesystem::path& path);

}  // namespace tileloc
