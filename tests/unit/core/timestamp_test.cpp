#include "dlvins/core/timestamp.h"

#include <gtest/gtest.h>

namespace dlvins {
namespace {

TEST(Timestamp, ParsesDecimalSecondsExactly) {
  EXPECT_EQ(parseSeconds("1403636584.763555584"), 1403636584763555584LL);
  EXPECT_EQ(parseSeconds("1403636589.863555431"), 1403636589863555431LL);
  EXPECT_EQ(parseSeconds("0.5"), 500000000LL);
  EXPECT_EQ(parseSeconds("-0.25"), -250000000LL);
  EXPECT_EQ(parseSeconds("+3"), 3000000000LL);
  EXPECT_EQ(parseSeconds("12."), 12000000000LL);
  EXPECT_EQ(parseSeconds(".000000001"), 1LL);
  EXPECT_EQ(parseSeconds("0"), 0LL);
}

TEST(Timestamp, ParsesScientificNotationExactly) {
  // evo's V102.txt writes stamps like this (numpy savetxt %.18e).
  EXPECT_EQ(parseSeconds("1.403715529112143517e+09"), 1403715529112143517LL);
  EXPECT_EQ(parseSeconds("1.5E-3"), 1500000LL);
  EXPECT_EQ(parseSeconds("2e0"), 2000000000LL);
}

TEST(Timestamp, RoundsBelowOneNanosecondToNearest) {
  EXPECT_EQ(parseSeconds("0.0000000014"), 1LL);
  EXPECT_EQ(parseSeconds("0.0000000015"), 2LL);
  EXPECT_EQ(parseSeconds("1.4037155291121435179e+09"), 1403715529112143518LL);
}

TEST(Timestamp, RejectsWhatIsNotANumber) {
  for (const char* bad : {"", "abc", "1.2.3", "1e", "nan", "inf", "1,5", "12x", "-", "e5", "1e+"})
    EXPECT_FALSE(parseSeconds(bad).has_value()) << bad;
  EXPECT_FALSE(parseSeconds("1e30").has_value()) << "overflow of int64 nanoseconds";
}

TEST(Timestamp, FormatsWithNineDecimalsAndRoundTrips) {
  EXPECT_EQ(formatSeconds(1403636584763555584LL), "1403636584.763555584");
  EXPECT_EQ(formatSeconds(5LL), "0.000000005");
  EXPECT_EQ(formatSeconds(-1500000000LL), "-1.500000000");
  for (const Timestamp t : {0LL, 1LL, 999999999LL, 1403715529112143517LL, -7LL})
    EXPECT_EQ(parseSeconds(formatSeconds(t)), t);
}

TEST(Timestamp, ParsesIntegerNanoseconds) {
  EXPECT_EQ(parseNanoseconds("1403636584763555584"), 1403636584763555584LL);
  EXPECT_FALSE(parseNanoseconds("1.5").has_value());
  EXPECT_FALSE(parseNanoseconds("").has_value());
  EXPECT_FALSE(parseNanoseconds("99999999999999999999").has_value());
}

TEST(Timestamp, SecondsConversions) {
  EXPECT_EQ(fromSeconds(1.25), 1250000000LL);
  EXPECT_DOUBLE_EQ(toSeconds(2500000000LL), 2.5);
}

}  // namespace
}  // namespace dlvins
