#include "engine/json_input.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace saa::engine {
namespace {

std::string ErrorOf(const std::string& text, const JsonLimits& limits = {}) {
  try {
    ParseJsonStrictly(text, "in.json", limits);
  } catch (const InputError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(JsonInput, AcceptsWhatTheDomParserAcceptsAndGivesTheSameDocument) {
  const std::string text = R"({"a": [1, 2.5, -3, 18446744073709551615, {"b": null, "c": "x\u00e9"}], "d": true, "e": {}})";
  EXPECT_EQ(ParseJsonStrictly(text, "in.json"), nlohmann::json::parse(text));
  EXPECT_EQ(ParseJsonStrictly("  [ ]  ", "in.json"), nlohmann::json::array());
}

TEST(JsonInput, NestingBeyondTheLimitIsRejectedWithoutRecursion) {
  // 100 000 levels: a recursive reader would overflow the stack here.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const std::string e = ErrorOf(deep);
  EXPECT_NE(e.find("in.json: /0/0/0"), std::string::npos) << e.substr(0, 200);
  EXPECT_NE(e.find("nested deeper than 64 levels"), std::string::npos) << e.substr(0, 200);
  // Exactly at the limit is fine; one more is not.
  const JsonLimits three{1 << 20, 3, "a test"};
  EXPECT_EQ(ErrorOf(R"({"a": {"b": [1]}})", three), "accepted");
  EXPECT_EQ(ErrorOf(R"({"a": {"b": [[1]]}})", three), "in.json: /a/b/0: nested deeper than 3 levels");
}

TEST(JsonInput, DuplicateKeysNameTheirPointer) {
  EXPECT_EQ(ErrorOf(R"({"sim": {"dt_s": 0.001, "dt_s": 0.002}})"),
            "in.json: /sim/dt_s: duplicate key (each key may appear once in an object)");
  EXPECT_EQ(ErrorOf(R"({"a": [{"x": 1}, {"y": 1, "y": 2}]})"),
            "in.json: /a/1/y: duplicate key (each key may appear once in an object)");
  // The same key in sibling objects is not a duplicate.
  EXPECT_EQ(ErrorOf(R"({"a": {"x": 1}, "b": {"x": 1}})"), "accepted");
}

TEST(JsonInput, NumberOverflowNamesThePointerAndTheLiteral) {
  EXPECT_EQ(ErrorOf(R"({"scenario": {"duration_s": 1e400}})"),
            "in.json: /scenario/duration_s = 1e400: number out of range (a double holds magnitudes up to 1.8e308)");
  EXPECT_EQ(ErrorOf(R"({"o": [1, 2, -1e999]})"),
            "in.json: /o/2 = -1e999: number out of range (a double holds magnitudes up to 1.8e308)");
  EXPECT_EQ(ErrorOf("1e400"), "in.json: / = 1e400: number out of range (a double holds magnitudes up to 1.8e308)");
  EXPECT_EQ(ErrorOf(R"({"x": 1.7e308})"), "accepted");
}

TEST(JsonInput, ByteOrderMarkSizeAndSyntaxAreClearErrors) {
  EXPECT_EQ(ErrorOf("\xEF\xBB\xBF{}"),
            "in.json: starts with a UTF-8 byte-order mark; JSON (RFC 8259) must not: save it without one");
  EXPECT_EQ(ErrorOf(std::string(100, ' ') + "{}", {64, 8, "a test"}),
            "in.json: 102 bytes, larger than the 0 MiB limit for a test");
  const std::string e = ErrorOf(R"({"zones": )");
  EXPECT_EQ(e.rfind("in.json: invalid JSON: ", 0), 0u) << e;
  EXPECT_NE(e.find("line 1, column 11"), std::string::npos) << e;
  EXPECT_EQ(ErrorOf(R"({"a": 1} {"b": 2})").rfind("in.json: invalid JSON", 0), 0u);  // one document only
}

TEST(JsonInput, FilesBeyondTheSizeLimitAndDirectoriesAreRejected) {
  const std::string path = ::testing::TempDir() + "/big.json";
  std::ofstream(path) << "[" << std::string(3 << 20, ' ') << "]";
  try {
    ReadJsonFile(path, {1 << 20, 8, "a test"});
    FAIL() << "accepted an oversized file";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": larger than the 1 MiB limit for a test");
  }
  EXPECT_EQ(ReadJsonFile(path), nlohmann::json::array());  // within the default limit
  try {
    ReadJsonFile(::testing::TempDir());
    FAIL() << "read a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace saa::engine
