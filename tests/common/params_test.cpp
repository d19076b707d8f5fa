// SPDX-License-Identifier: MIT
// The parameter-table machinery on a table of its own (not lucid's): a row gives the struct its
// default, the reader its check and message, the command line its value and the reference its
// line; a section's own check runs on demand; a key is defined once.
#include "lucid/common/params.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace lucid {
namespace {

struct Toy;
const ParamTable<Toy>& toy_table();

struct Toy {
  double gain{};
  int64_t count{};
  bool on{};
  std::string mode{};
  std::vector<double> weights{};
  std::vector<std::string> inputs{};
  Toy() { toy_table().set_defaults(*this); }
};

const ParamTable<Toy>& toy_table() {
  static const ParamTable<Toy> table(
      "toy", "A table for the test",
      {
          number("gain", &Toy::gain, 2.5, {0, 10, true}, "N/m", "a gain | with a pipe"),
          integer("count", &Toy::count, 3, 1, 5, "a count"),
          flag("on", &Toy::on, true, "a switch"),
          choice("mode", &Toy::mode, "slow", {"slow", "fast"}, "a mode"),
          numbers("weights", &Toy::weights, std::vector<double>{1.0, 2.0}, {-1, 1e3}, "kg", "weights"),
          names("inputs", &Toy::inputs, std::vector<std::string>{"a"}, {"a", "b", "c"}, "inputs"),
      },
      [](const Toy& t) {
        if (t.weights.size() != static_cast<std::size_t>(t.count) && t.count != 3) {
          throw ConfigError("toy: weights must have count elements");
        }
      });
  return table;
}

std::string error_of(const std::string& toml) {
  Toy t;
  ParamRegistry r;
  r.add(toy_table(), t);
  try {
    r.apply_text(toml, "toy.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Params, TheRowsGiveTheStructItsDefaults) {
  const Toy t;
  EXPECT_EQ(t.gain, 2.5);
  EXPECT_EQ(t.count, 3);
  EXPECT_TRUE(t.on);
  EXPECT_EQ(t.mode, "slow");
  EXPECT_EQ(t.weights, (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(t.inputs, (std::vector<std::string>{"a"}));
}

TEST(Params, TheReaderAppliesAndChecksEveryKind) {
  Toy t;
  ParamRegistry r;
  r.add(toy_table(), t);
  r.apply_text("[toy]\ngain = 7.0\ncount = 5\non = false\nmode = \"fast\"\nweights = [3.0]\ninputs = [\"c\", \"b\"]\n",
               "toy.toml");
  EXPECT_EQ(t.gain, 7.0);
  EXPECT_EQ(t.count, 5);
  EXPECT_FALSE(t.on);
  EXPECT_EQ(t.mode, "fast");
  EXPECT_EQ(t.weights, (std::vector<double>{3.0}));
  EXPECT_EQ(t.inputs, (std::vector<std::string>{"c", "b"}));
  r.apply_value("toy.weights", "4,5", "--toy.weights");
  EXPECT_EQ(t.weights, (std::vector<double>{4.0, 5.0}));
  EXPECT_EQ(r.to_toml(),
            "[toy]\ngain = 7.0\ncount = 5\non = false\nmode = \"fast\"\nweights = [4.0, 5.0]\ninputs = [\"c\", "
            "\"b\"]\n");
}

TEST(Params, ABadValueNamesFileLineKeyValueAndWhatIsAllowed) {
  EXPECT_EQ(error_of("[toy]\ngain = 0.0\n"), "toy.toml:2: toy.gain: value 0.0 is out of range (allowed: (0, 10] N/m)");
  EXPECT_EQ(error_of("[toy]\n\ncount = 6\n"),
            "toy.toml:3: toy.count: value 6 is out of range (allowed: integer in [1, 5])");
  EXPECT_NE(error_of("[toy]\nmode = \"medium\"\n").find("allowed: one of: slow, fast"), std::string::npos);
  EXPECT_NE(error_of("[toy]\ninputs = [\"a\", \"a\"]\n").find("appears twice"), std::string::npos);
  EXPECT_NE(error_of("[toy]\nweights = [1.0, -2.0]\n").find("element 1"), std::string::npos);
  EXPECT_NE(error_of("[toy]\ngains = 1.0\n").find("unknown key 'toy.gains' (known in [toy]: gain, count"),
            std::string::npos);
  EXPECT_NE(error_of("[toy]\non = 1\n").find("not a boolean"), std::string::npos);
}

TEST(Params, TheSectionCheckRunsOnDemand) {
  Toy t;
  EXPECT_NO_THROW(toy_table().check(t));
  t.count = 4;
  EXPECT_THROW(toy_table().check(t), ConfigError);
}

TEST(Params, AKeyIsDefinedOnce) {
  Toy a, b;
  ParamRegistry r;
  r.add(toy_table(), a);
  EXPECT_THROW(r.add(toy_table(), b), ConfigError);
}

TEST(Params, TheReferenceHasARowPerKeyWithItsDefaultAndAllowedValues) {
  Toy t;
  t.gain = 9.0;  // the reference shows the table's default, not the bound value
  ParamRegistry r;
  r.add(toy_table(), t);
  const std::string md = r.reference_markdown();
  EXPECT_NE(md.find("## [toy]\n\nA table for the test.\n"), std::string::npos) << md;
  EXPECT_NE(md.find("| `gain` | `2.5` | (0, 10] N/m | a gain \\| with a pipe |"), std::string::npos) << md;
  EXPECT_NE(md.find("| `inputs` | `[\"a\"]` | array of distinct names from: a, b, c | inputs |"), std::string::npos)
      << md;
  ASSERT_NE(r.find("toy.count"), nullptr);
  EXPECT_EQ(r.find("toy.count")->default_value, "3");
}

}  // namespace
}  // namespace lucid
