// Strict JSON parser and canonical writer of the runtime.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "libfit/runtime/json.hpp"
#include "sweep.hpp"

namespace libfit::runtime {
namespace {

std::string Error(std::string_view text) {
  Json j;
  JsonError e;
  if (ParseJson(text, &j, &e)) return "ok";
  return std::to_string(e.line) + ":" + std::to_string(e.column) + ": " + e.message;
}

TEST(Json, RejectsNonStrictInput) {
  EXPECT_EQ(Error(""), "1:1: unexpected end of input, expected a value");
  EXPECT_EQ(Error("{\"a\": 1,}"), "1:9: expected a string key");
  EXPECT_EQ(Error("[1, 2,]"), "1:7: unexpected character, expected a value");
  EXPECT_EQ(Error("{\"a\": 1, \"a\": 2}"), "1:10: duplicate key");
  EXPECT_EQ(Error("[NaN]"), "1:2: unexpected character, expected a value");
  EXPECT_EQ(Error("[01]"), "1:3: leading zero in a number");
  EXPECT_EQ(Error("[1.]"), "1:4: expected a digit");
  EXPECT_EQ(Error("[1e999]"), "1:2: number out of range of a double");
  EXPECT_EQ(Error("[\"a\nb\"]"), "1:4: control character in a string");
  EXPECT_EQ(Error("[\"\\x\"]"), "1:4: invalid escape in a string");
  EXPECT_EQ(Error("[\"\xff\"]"), "1:3: invalid UTF-8 byte");
  EXPECT_EQ(Error("[\"\xc3\"]"), "1:4: invalid UTF-8 continuation byte");
  EXPECT_EQ(Error("[\"\xe0\x80\x80\"]"), "1:3: invalid UTF-8 sequence");  // overlong
  EXPECT_EQ(Error("[\"\\ud800\"]"), "1:9: unpaired high surrogate in \\u escape");
  EXPECT_EQ(Error("{} x"), "1:4: unexpected data after the JSON document");
  EXPECT_EQ(Error("{\n  \"a\": tru\n}"), "2:11: invalid literal");
  EXPECT_EQ(Error(std::string(65, '[') + std::string(65, ']')), "1:65: nesting deeper than 64 levels");
  EXPECT_EQ(Error(std::string(64, '[') + std::string(64, ']')), "ok");
  EXPECT_EQ(Error("{\"a\": [1, {\"b\": null}], \"c\": \"\\u00e9\\ud83d\\ude00\"}"), "ok");
}

TEST(Json, ParsesValues) {
  Json j;
  JsonError e;
  ASSERT_TRUE(ParseJson(" {\"a\": [1, -2.5e-3, true, false, null], \"s\": \"q\\\"\\\\\\/\\n\\u00e9\"} ", &j, &e));
  ASSERT_TRUE(j.is_object());
  const Json* a = j.Find("a");
  ASSERT_NE(a, nullptr);
  ASSERT_EQ(a->array().size(), 5u);
  EXPECT_EQ(a->array()[1].number(), -2.5e-3);
  EXPECT_TRUE(a->array()[2].boolean());
  EXPECT_TRUE(a->array()[4].is_null());
  EXPECT_EQ(j.Find("s")->string(), "q\"\\/\n\xc3\xa9");
  EXPECT_EQ(a->offset(), 7u);
}

TEST(Json, CanonicalWriter) {
  Json j = Json::Object();
  j.Set("n", 1500.0);

  EXPECT_EQ(WriteJson(Json(0.1), JsonStyle::kCompact), "0.1");
  EXPECT_EQ(WriteJson(Json(1e21), JsonStyle::kCompact), "1e+21");
  EXPECT_EQ(WriteJson(Json(std::string("a\"\\\n\x01")), JsonStyle::kCompact), "\"a\\\"\\\\\\n\\u0001\"");
  EXPECT_THROW(WriteJson(Json(std::numeric_limits<double>::infinity()), JsonStyle::kCompact), std::invalid_argument);
  Json doc = Json::Object();
  doc.Set("a", 1);
  Json inner = Json::Object();
  inner.Set("min", 0);
  inner.Set("max", 2);
  doc.Set("env", inner);
  Json arr = Json::Array();
  arr.Push(inner);
  doc.Set("list", arr);
  doc.Set("empty", Json::Array());
  EXPECT_EQ(WriteJson(doc, JsonStyle::kCompact), "{\"a\":1,\"env\":{\"min\":0,\"max\":2},\"list\":[{\"min\":0,\"max\":2}],\"empty\":[]}");
  EXPECT_EQ(WriteJson(doc, JsonStyle::kPretty),
            "{\n  \"a\": 1,\n  \"env\": {\"min\": 0, \"max\": 2},\n  \"list\": [\n    {\"min\": 0, \"max\": 2}\n  ],\n"
            "  \"empty\": []\n}\n");
}

// Doubles survive write + parse bit-exactly (shortest round-trip text).
TEST(Json, NumbersRoundTripExactly) {
  std::mt19937_64 rng(test::Seed());
  const int n = test::Sweeps() * 10;
  for (int i = 0; i < n; ++i) {
    double v;
    do {
      const std::uint64_t bits = rng();
      std::memcpy(&v, &bits, sizeof v);
    } while (!std::isfinite(v));
    const std::string text = WriteJson(Json(v), JsonStyle::kCompact);
    Json back;
    JsonError e;
    ASSERT_TRUE(ParseJson(text, &back, &e)) << text << ": " << e.message;
    std::uint64_t a, b;
    const double w = back.number();
    std::memcpy(&a, &v, sizeof a);
    std::memcpy(&b, &w, sizeof b);
    ASSERT_EQ(a, b) << text;
  }
}

TEST(Json, LineColumn) {
  long l, c;
  LineColumn("ab\ncd\n", 4, &l, &c);
  EXPECT_EQ(l, 2);
  EXPECT_EQ(c, 2);
  LineColumn("ab", 99, &l, &c);
  EXPECT_EQ(l, 1);
  EXPECT_EQ(c, 3);
}

// Duplicates in a large object are found (hashed past 16 members) at the
// second occurrence, escaped spellings included; so is the first duplicate.
TEST(Json, DuplicateKeysInLargeObjects) {
  std::string text = "{";
  for (int i = 0; i < 5000; ++i) text += (i ? ", \"k" : "\"k") + std::to_string(i) + "\": " + std::to_string(i);
  EXPECT_EQ(Error(text + "}"), "ok");
  const std::size_t col = text.size() + 3;  // after ", "
  EXPECT_EQ(Error(text + ", \"k17\": 0}"), "1:" + std::to_string(col) + ": duplicate key");
  EXPECT_EQ(Error(text + ", \"\\u006b3\": 0}"), "1:" + std::to_string(col) + ": duplicate key");  // "k3"
  EXPECT_EQ(Error("{\"a\": 1, \"b\": 2, \"\\u0061\": 3}"), "1:18: duplicate key");
  EXPECT_EQ(Error("{\"a\": {\"a\": 1}, \"b\": {\"a\": 2}}"), "ok");  // per object
}

TEST(Json, UnderflowReadsAsZeroOrSubnormal) {
  Json j;
  ASSERT_TRUE(ParseJson("[1e-400, -1e-400, 2e-310, 4.9e-324]", &j, nullptr));
  EXPECT_EQ(j.array()[0].number(), 0.0);
  EXPECT_TRUE(std::signbit(j.array()[1].number()));
  EXPECT_EQ(j.array()[2].number(), 2e-310);
  EXPECT_EQ(j.array()[3].number(), std::numeric_limits<double>::denorm_min());
}

// The compact value: copies are deep, moves leave null, every type survives,
// offsets are kept, and the wrong accessor gives a default.
TEST(Json, CompactValuesCopyMoveAndAccess) {
  static_assert(sizeof(Json) == 16, "a value is 16 bytes");
  Json j;
  ASSERT_TRUE(ParseJson("{\"a\": [1, \"two\", {\"c\": true}], \"s\": \"\", \"e\": [], \"o\": {}}", &j, nullptr));
  Json copy = j;
  EXPECT_TRUE(copy == j);
  copy.Set("a", Json(3.0));
  EXPECT_EQ(j.Find("a")->array().size(), 3u);  // the original is untouched
  EXPECT_EQ(j.Find("a")->array()[1].string(), "two");
  EXPECT_EQ(j.Find("a")->array()[2].offset(), 17u);
  Json moved = std::move(copy);
  EXPECT_EQ(moved.Find("a")->number(), 3.0);
  EXPECT_TRUE(j.Find("s")->is_string());
  EXPECT_EQ(j.Find("s")->string(), "");
  EXPECT_TRUE(j.Find("e")->is_array() && j.Find("e")->array().empty());
  EXPECT_TRUE(j.Find("o")->is_object() && j.Find("o")->members().empty());
  EXPECT_EQ(j.Find("a")->number(), 0.0);     // an array asked for a number
  EXPECT_EQ(j.Find("a")->string(), "");      // ... for a string
  EXPECT_TRUE(Json(2.0).members().empty());  // a number asked for members
  Json self = j;
  self = self;  // self-assignment keeps the value
  EXPECT_TRUE(self == j);
  EXPECT_EQ(WriteJson(j, JsonStyle::kCompact), "{\"a\":[1,\"two\",{\"c\":true}],\"s\":\"\",\"e\":[],\"o\":{}}");
}

}  // namespace
}  // namespace libfit::runtime
