// Config files: values land in the bound variables; every error names file, place and key.
#include "services/runtime/config.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/util/test_paths.h"

namespace mocap::runtime {
namespace {

struct Settings {
  double rate_hz = 100;
  int cameras = 4;
  int64_t first_frame = 0;
  bool record = false;
  std::string name = "tracker";
  std::vector<std::string> inputs;
  std::vector<double> gains;
  ConfigSchema schema;
  Settings() {
    schema.Bind("rate_hz", &rate_hz, "frames per second");
    schema.Bind("cameras", &cameras);
    schema.Bind("first_frame", &first_frame);
    schema.Bind("record", &record);
    schema.Bind("name", &name);
    schema.Bind("bus.sub", &inputs);
    schema.Bind("filter.gains", &gains);
  }
};

std::filesystem::path Write(const std::string& name, const std::string& text) {
  const auto path = testing::ScratchDir() / name;
  std::ofstream(path) << text;
  return path;
}

TEST(RuntimeConfig, YamlValuesAndNestedKeys) {
  Settings s;
  const auto path = Write("ok.yaml",
                          "rate_hz: 240\ncameras: 12\nfirst_frame: 5000000000\nrecord: true\n"
                          "name: 7\nbus:\n  sub: [tcp://10.0.0.1:6100, tcp://10.0.0.2:6100]\n"
                          "filter:\n  gains: [0.5, 1]\n");
  ASSERT_TRUE(s.schema.LoadFile(path).ok());
  EXPECT_EQ(s.rate_hz, 240);
  EXPECT_EQ(s.cameras, 12);
  EXPECT_EQ(s.first_frame, 5'000'000'000);
  EXPECT_TRUE(s.record);
  EXPECT_EQ(s.name, "7");  // a plain YAML scalar is fine for a string key
  EXPECT_EQ(s.inputs, (std::vector<std::string>{"tcp://10.0.0.1:6100", "tcp://10.0.0.2:6100"}));
  EXPECT_EQ(s.gains, (std::vector<double>{0.5, 1.0}));
}

TEST(RuntimeConfig, JsonValues) {
  Settings s;
  const auto path = Write("ok.json", R"({"rate_hz": 60.5, "bus": {"sub": "tcp://h:1"}})");
  ASSERT_TRUE(s.schema.LoadFile(path).ok());
  EXPECT_EQ(s.rate_hz, 60.5);
  EXPECT_EQ(s.inputs, std::vector<std::string>{"tcp://h:1"});
  EXPECT_EQ(s.cameras, 4);  // untouched
}

TEST(RuntimeConfig, EmptyFileChangesNothing) {
  Settings s;
  ASSERT_TRUE(s.schema.LoadFile(Write("empty.yaml", "")).ok());
  EXPECT_EQ(s.rate_hz, 100);
}

TEST(RuntimeConfig, MissingFile) {
  Settings s;
  const Status st = s.schema.LoadFile("no/such/tracker.yaml");
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("no/such/tracker.yaml"), std::string::npos);
}

TEST(RuntimeConfig, UnknownKeyNamesFileLineAndKnownKeys) {
  Settings s;
  const auto path = Write("typo.yaml", "rate_hz: 120\nrat_hz: 240\n");
  const Status st = s.schema.LoadFile(path);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(path.string() + ":2:1: unknown key 'rat_hz'"), std::string::npos)
      << st.message();
  EXPECT_NE(st.message().find("rate_hz"), std::string::npos);
  EXPECT_EQ(s.rate_hz, 100) << "nothing is assigned from an invalid file";
}

TEST(RuntimeConfig, WrongTypeNamesKeyPositionAndValue) {
  Settings s;
  const auto path = Write("type.yaml", "cameras: 4\nrate_hz: fast\n");
  const Status st = s.schema.LoadFile(path);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(path.string() + ":2:10: key 'rate_hz': expected a number, got string \"fast\""),
            std::string::npos)
      << st.message();
  Settings t;
  EXPECT_NE(t.schema.LoadText("cameras: 2.5", "c.yaml", ConfigFormat::kYaml).message().find(
                "key 'cameras': expected an integer, got number 2.5"),
            std::string::npos);
  EXPECT_NE(t.schema.LoadText("record: 1", "c.yaml", ConfigFormat::kYaml).message().find(
                "expected true or false"),
            std::string::npos);
  EXPECT_NE(t.schema.LoadText("rate_hz: {a: 1}", "c.yaml", ConfigFormat::kYaml).message().find(
                "key 'rate_hz': expected a number, got a map"),
            std::string::npos);
  EXPECT_NE(t.schema.LoadText("bus: {sub: [1, 2]}", "c.yaml", ConfigFormat::kYaml).message().find(
                "key 'bus.sub': expected a list of strings"),
            std::string::npos);
  EXPECT_NE(t.schema.LoadText(R"({"name": 3})", "c.json", ConfigFormat::kJson).message().find(
                "c.json: key 'name': expected a string, got number 3"),
            std::string::npos);
}

TEST(RuntimeConfig, SyntaxErrorsNameThePlace) {
  Settings s;
  const Status yaml = s.schema.LoadText("rate_hz: [1, 2\ncameras: 3\n", "bad.yaml", ConfigFormat::kYaml);
  ASSERT_FALSE(yaml.ok());
  EXPECT_NE(yaml.message().find("bad.yaml:"), std::string::npos) << yaml.message();
  EXPECT_NE(yaml.message().find("YAML syntax error"), std::string::npos) << yaml.message();
  const Status json = s.schema.LoadText("{\"rate_hz\": }", "bad.json", ConfigFormat::kJson);
  ASSERT_FALSE(json.ok());
  EXPECT_NE(json.message().find("bad.json: JSON parse error at line 1"), std::string::npos)
      << json.message();
  const Status list = s.schema.LoadText("- a\n- b\n", "list.yaml", ConfigFormat::kYaml);
  EXPECT_NE(list.message().find("list.yaml:1:1: expected a map of keys"), std::string::npos)
      << list.message();
}

TEST(RuntimeConfig, AllErrorsReportedTogether) {
  Settings s;
  const Status st = s.schema.LoadText("a: 1\nrate_hz: x\nb: 2\n", "m.yaml", ConfigFormat::kYaml);
  EXPECT_NE(st.message().find("'a'"), std::string::npos);
  EXPECT_NE(st.message().find("'rate_hz'"), std::string::npos);
  EXPECT_NE(st.message().find("'b'"), std::string::npos);
}

}  // namespace
}  // namespace mocap::runtime
