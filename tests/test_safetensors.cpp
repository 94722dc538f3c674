// safetensors: round trips (F32 exact, F16 within half precision), a file assembled byte by byte
// per the format, half conversion edge cases, and every malformed input failing with a clear message.
#define BOOST_TEST_MODULE safetensors
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "longmotion/nn/layers.h"
#include "longmotion/nn/safetensors.h"

using namespace lm::nn;

namespace {
bool has(const lm::Error& e, const std::string& s) {
  bool ok = std::string(e.what()).find(s) != std::string::npos;
  if (!ok) BOOST_TEST_MESSAGE("message was: " << e.what());
  return ok;
}
#define THROWS_WITH(expr, text) BOOST_CHECK_EXCEPTION(expr, lm::Error, [](const lm::Error& e) { return has(e, text); })

std::string le64(uint64_t v) {
  std::string s;
  for (int i = 0; i < 8; ++i) s.push_back(char((v >> (8 * i)) & 0xff));
  return s;
}
// header JSON + raw data → a safetensors byte string
std::string file(const std::string& header, const std::string& data) { return le64(header.size()) + header + data; }

std::string f32bytes(std::initializer_list<float> v) {
  std::string s;
  for (float f : v) {
    uint32_t b;
    std::memcpy(&b, &f, 4);
    for (int i = 0; i < 4; ++i) s.push_back(char((b >> (8 * i)) & 0xff));
  }
  return s;
}

struct Model {
  ParamStore ps;
  MLP mlp;
  BiLSTM lstm;
  explicit Model(uint64_t seed) {
    Rng rng(seed);
    mlp = MLP(ps, "mlp", {5, 8, 3}, rng);
    lstm = BiLSTM(ps, "lstm", 3, 4, rng);
  }
};
}  // namespace

BOOST_AUTO_TEST_CASE(round_trip_f32_and_f16) {
  Model a(1), b(2), c(3);
  std::string bytes = encodeParams(a.ps, Dtype::F32, {{"format", "pt"}, {"model", "test"}});
  BOOST_TEST(bytes.size() % 4 == 0u);
  decodeParams(b.ps, bytes, "mem");
  for (size_t i = 0; i < a.ps.size(); ++i)
    BOOST_TEST((a.ps.all()[i]->value.data == b.ps.all()[i]->value.data), a.ps.all()[i]->name);
  std::map<std::string, std::string> meta;
  auto m = decodeSafetensors(bytes, "mem", &meta);
  BOOST_TEST(m.size() == a.ps.size());
  BOOST_TEST(meta["model"] == "test");
  // file path version
  auto path = (std::filesystem::temp_directory_path() / "lm_test_params.safetensors").string();
  saveParams(a.ps, path, Dtype::F16);
  loadParams(c.ps, path);
  for (size_t i = 0; i < a.ps.size(); ++i) {
    const Mat &x = a.ps.all()[i]->value.data, &y = c.ps.all()[i]->value.data;
    BOOST_TEST(((x - y).array().abs() <= x.array().abs() * (1.f / 1024.f) + 1e-7f).all(), a.ps.all()[i]->name);
  }
  BOOST_TEST(std::filesystem::file_size(path) < bytes.size());
  std::filesystem::remove(path);
  THROWS_WITH(loadParams(c.ps, path), "cannot open file");
}

BOOST_AUTO_TEST_CASE(half_conversion) {
  BOOST_TEST(floatToHalf(1.f) == 0x3c00);
  BOOST_TEST(floatToHalf(-2.f) == 0xc000);
  BOOST_TEST(floatToHalf(65504.f) == 0x7bff);
  BOOST_TEST(floatToHalf(65520.f) == 0x7c00);               // rounds to +inf
  BOOST_TEST(floatToHalf(1.f + 1.f / 2048.f) == 0x3c00);    // tie → even
  BOOST_TEST(floatToHalf(1.f + 3.f / 2048.f) == 0x3c02);    // tie → even (up)
  BOOST_TEST(floatToHalf(std::ldexp(1.f, -24)) == 0x0001);  // smallest subnormal
  BOOST_TEST(floatToHalf(1e-9f) == 0x0000);
  BOOST_TEST(floatToHalf(-INFINITY) == 0xfc00);
  BOOST_TEST(std::isnan(halfToFloat(floatToHalf(NAN))));
  BOOST_TEST(halfToFloat(0x3555) == 0.333251953125f);
  BOOST_TEST(halfToFloat(0x0001) == std::ldexp(1.f, -24));
  BOOST_TEST(halfToFloat(0x8000) == 0.f);
  for (uint32_t h = 0; h < 0x7c00; ++h) BOOST_TEST_REQUIRE(floatToHalf(halfToFloat(uint16_t(h))) == h);
}

BOOST_AUTO_TEST_CASE(hand_assembled_file) {
  // Two tensors, one F32 [2] and one F16 [1, 2], plus metadata; header padded with spaces.
  std::string header =
      R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
      R"("b":{"dtype":"F16","shape":[1,2],"data_offsets":[8,12]},"__metadata__":{"format":"pt"}})";
  header += "   ";
  std::string data = f32bytes({1.f, -2.5f});
  data += std::string("\x00\x38", 2);  // F16 0.5
  data += std::string("\x00\xbc", 2);  // F16 -1
  std::string bytes = le64(header.size()) + header + data;
  BOOST_TEST(bytes.substr(0, 8) == std::string("\x90\x00\x00\x00\x00\x00\x00\x00", 8));  // 144-byte header
  std::map<std::string, std::string> meta;
  auto m = decodeSafetensors(bytes, "hand", &meta);
  BOOST_TEST(m.size() == 2u);
  BOOST_TEST(m["a"].shape == (Shape{2}));
  BOOST_TEST(m["a"].ptr()[0] == 1.f);
  BOOST_TEST(m["a"].ptr()[1] == -2.5f);
  BOOST_TEST(m["b"].shape == (Shape{1, 2}));
  BOOST_TEST(m["b"].ptr()[0] == 0.5f);
  BOOST_TEST(m["b"].ptr()[1] == -1.f);
  BOOST_TEST(meta["format"] == "pt");
  // our encoder produces the same layout for the F32 tensor
  Tensor a = Tensor::from(Shape{2}, {1.f, -2.5f});
  std::string ours = encodeSafetensors({{"a", &a}});
  uint64_t hl = 0;
  for (int i = 0; i < 8; ++i) hl |= uint64_t(uint8_t(ours[i])) << (8 * i);
  BOOST_TEST(hl % 8 == 0u);
  BOOST_TEST(ours.substr(8 + hl) == f32bytes({1.f, -2.5f}));
  BOOST_TEST(ours.substr(8, hl).find(R"("data_offsets":[0,8])") != std::string::npos);
}

BOOST_AUTO_TEST_CASE(malformed_inputs) {
  const std::string d8 = f32bytes({1.f, 2.f});
  auto ok = [](const std::string& extra = "") {
    return R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[0,8])" + extra + "}}";
  };
  BOOST_CHECK_NO_THROW(decodeSafetensors(file(ok(), d8)));
  THROWS_WITH(decodeSafetensors(std::string("\x01\x02", 2), "f.st"), "safetensors 'f.st': file is 2 bytes, too short");
  THROWS_WITH(decodeSafetensors(le64(1000) + "{}"), "header length 1000 exceeds the 2 bytes");
  THROWS_WITH(decodeSafetensors(file("{\"x\": [1, 2", "")), "header is not valid JSON");
  THROWS_WITH(decodeSafetensors(file("[1,2]", "")), "header is not a JSON object");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"I64","shape":[1],"data_offsets":[0,8]}})", d8)),
              "tensor 'x': dtype 'I64' is not supported (F32, F16 and I8 with row scales only)");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"BF16","shape":[4],"data_offsets":[0,8]}})", d8)),
              "dtype 'BF16' is not supported");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"shape":[2],"data_offsets":[0,8]}})", d8)), "missing or non-string dtype");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})", d8)),
              "shape entries must be non-negative integers");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[0]}})", d8)),
              "data_offsets must be an array [begin, end]");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[8,16]}})", d8)),
              "tensor 'x': data_offsets [8, 16] out of range (data section has 8 bytes)");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"F32","shape":[2],"data_offsets":[4,0]}})", d8)), "out of range");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})", d8)),
              "data_offsets span 8 bytes but F32 shape needs 12");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"F32","shape":[65536,65536,65536],"data_offsets":[0,8]}})", d8)),
              "more than the file holds");
  THROWS_WITH(decodeSafetensors(file(R"({"x":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                                     R"("y":{"dtype":"F32","shape":[1],"data_offsets":[2,6]}})", d8)),
              "tensors 'x' and 'y' overlap");
  THROWS_WITH(decodeSafetensors(file(R"({"__metadata__":{"a":1}})", "")), "__metadata__ value 'a' is not a string");
  // truncated: the data section is shorter than the header promises
  THROWS_WITH(decodeSafetensors(file(ok(), d8.substr(0, 5)), "cut.st"),
              "safetensors 'cut.st': tensor 'x': data_offsets [0, 8] out of range (data section has 5 bytes)");
  // writer-side errors
  Tensor t = Tensor::zeros(Shape{2});
  THROWS_WITH(encodeSafetensors({{"a", &t}, {"a", &t}}), "duplicate tensor name 'a'");
  THROWS_WITH(encodeSafetensors({{"__metadata__", &t}}), "invalid tensor name");
}

BOOST_AUTO_TEST_CASE(params_by_name_errors) {
  Model a(1);
  std::string bytes = encodeParams(a.ps);
  // missing name
  ParamStore more;
  Rng rng(5);
  MLP(more, "mlp", {5, 8, 3}, rng);
  BiLSTM(more, "lstm", 3, 4, rng);
  more.add("extra.weight", Shape{2});
  THROWS_WITH(decodeParams(more, bytes, "w.st"), "safetensors 'w.st': missing tensor 'extra.weight'");
  // wrong shape
  ParamStore other;
  MLP(other, "mlp", {5, 9, 3}, rng);
  BiLSTM(other, "lstm", 3, 4, rng);
  THROWS_WITH(decodeParams(other, bytes), "tensor 'mlp.0.weight' has shape [8, 5], parameter expects [9, 5]");
  // extra tensor in file: error unless allowed; nothing modified on error
  ParamStore fewer;
  MLP m(fewer, "mlp", {5, 8, 3}, rng);
  Tensor before = fewer.get("mlp.0.weight").value;
  THROWS_WITH(decodeParams(fewer, bytes), "unexpected tensor 'lstm.");
  BOOST_TEST((fewer.get("mlp.0.weight").value.data == before.data));
  decodeParams(fewer, bytes, "buffer", true);
  BOOST_TEST((fewer.get("mlp.0.weight").value.data == a.ps.get("mlp.0.weight").value.data));
}

// Q8: matrices of ≥ 1024 elements as int8 rows with float32 scales, the rest float16; decoding
// dequantizes and hides the scales; every element within half a step of its row's scale.
BOOST_AUTO_TEST_CASE(q8_round_trip_and_errors) {
  Rng rng(5);
  Tensor big(Shape{40, 64}), wide(Shape{3, 8, 64}), small(Shape{8, 8}), bias(Shape{40});
  rng.fillNormal(big);
  rng.fillNormal(wide);
  rng.fillNormal(small);
  rng.fillNormal(bias);
  for (int c = 0; c < 64; ++c) big.ptr()[5 * 64 + c] = 0.f;  // an all-zero row
  big.ptr()[7 * 64 + 3] = 50.f;                              // a row with an outlier
  const std::string bytes = encodeSafetensors({{"big", &big}, {"wide", &wide}, {"small", &small}, {"bias", &bias}}, Dtype::Q8);
  const std::string f16 = encodeSafetensors({{"big", &big}, {"wide", &wide}, {"small", &small}, {"bias", &bias}}, Dtype::F16);
  BOOST_TEST(bytes.size() < f16.size() * 0.6);
  std::map<std::string, Tensor> m = decodeSafetensors(bytes);
  BOOST_TEST(m.size() == 4u);  // no ".q8_scale" entries
  for (const auto& [name, t] : std::map<std::string, const Tensor*>{{"big", &big}, {"wide", &wide}}) {
    const int64_t rows = t->shape.d[0], cols = t->numel() / rows;
    for (int64_t r = 0; r < rows; ++r) {
      float mx = 0, err = 0;
      for (int64_t c = 0; c < cols; ++c) {
        mx = std::max(mx, std::abs(t->ptr()[r * cols + c]));
        err = std::max(err, std::abs(t->ptr()[r * cols + c] - m[name].ptr()[r * cols + c]));
      }
      BOOST_TEST(err <= 0.5f * mx / 127.f * 1.0001f + 1e-12f, name << " row " << r << ": error " << err << ", max " << mx);
    }
  }
  for (int c = 0; c < 64; ++c) BOOST_TEST(m["big"].ptr()[5 * 64 + c] == 0.f);
  BOOST_TEST(m["big"].ptr()[7 * 64 + 3] == 50.f);
  for (int i = 0; i < 64; ++i) BOOST_TEST(m["small"].ptr()[i] == halfToFloat(floatToHalf(small.ptr()[i])));  // float16
  // the same bytes twice (deterministic)
  BOOST_TEST(encodeSafetensors({{"big", &big}, {"wide", &wide}, {"small", &small}, {"bias", &bias}}, Dtype::Q8) == bytes);
  // reserved names; I8 without scales; scales without I8
  Tensor s(Shape{2});
  THROWS_WITH(encodeSafetensors({{"x.q8_scale", &s}}, Dtype::Q8), "reserved");
  const std::string i8 = std::string(2, char(1)) + std::string(2, char(-1));
  THROWS_WITH(decodeSafetensors(file(R"({"w":{"dtype":"I8","shape":[2,2],"data_offsets":[0,4]}})", i8)), "without its row scales");
  THROWS_WITH(decodeSafetensors(file(R"({"w.q8_scale":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})", f32bytes({1.f}))),
              "row scales without");
  THROWS_WITH(decodeSafetensors(file(R"({"w":{"dtype":"I8","shape":[2,2],"data_offsets":[0,4]},)"
                                     R"("w.q8_scale":{"dtype":"F32","shape":[3],"data_offsets":[4,16]}})",
                                     i8 + f32bytes({1.f, 2.f, 3.f}))),
              "row scales");
  const std::map<std::string, Tensor> ok = decodeSafetensors(
      file(R"({"w":{"dtype":"I8","shape":[2,2],"data_offsets":[0,4]},"w.q8_scale":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
           i8 + f32bytes({0.5f, 2.f})));
  BOOST_TEST(ok.at("w").ptr()[0] == 0.5f);
  BOOST_TEST(ok.at("w").ptr()[3] == -2.f);
}
