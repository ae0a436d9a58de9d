// Escaping of database text for the report page.
#include "dashboard/html.h"

#include <cmath>

#include <gtest/gtest.h>

namespace mmrl::dashboard {
namespace {

constexpr char kAttack[] = "</script><img src=x onerror=alert(1)>";

TEST(HtmlTest, EscapesMarkupInText) {
  EXPECT_EQ(EscapeHtml(kAttack), "&lt;/script&gt;&lt;img src=x onerror=alert(1)&gt;");
  EXPECT_EQ(EscapeHtml("a & b \"c\" 'd'"), "a &amp; b &quot;c&quot; &#39;d&#39;");
  EXPECT_EQ(EscapeHtml("plain eta_f=0.2"), "plain eta_f=0.2");
  // UTF-8 passes through; invalid bytes and NUL become U+FFFD.
  EXPECT_EQ(EscapeHtml("\xCE\xB7=0.1"), "\xCE\xB7=0.1");
  EXPECT_EQ(EscapeHtml(std::string("a\xFF"
                                   "b\0c",
                                   5)),
            "a\xEF\xBF\xBD"
            "b\xEF\xBF\xBD"
            "c");
  EXPECT_EQ(EscapeHtml("\xC0\xAF"), "\xEF\xBF\xBD\xEF\xBF\xBD");  // overlong '/'
}

TEST(HtmlTest, JsonStringCannotCloseAScript) {
  const std::string j = JsonString(kAttack);
  EXPECT_EQ(j, "\"\\u003c/script\\u003e\\u003cimg src=x onerror=alert(1)\\u003e\"");
  EXPECT_EQ(j.find('<'), std::string::npos);
  EXPECT_EQ(j.find('>'), std::string::npos);
  EXPECT_EQ(JsonString("<!-- x -->"), "\"\\u003c!-- x --\\u003e\"");
  EXPECT_EQ(JsonString("q\"b\\n\n\t\x01"), "\"q\\\"b\\\\n\\n\\t\\u0001\"");
  EXPECT_EQ(JsonString("a&b'c"), "\"a\\u0026b\\u0027c\"");
  // JavaScript line separators and invalid UTF-8.
  EXPECT_EQ(JsonString("\xE2\x80\xA8\xE2\x80\xA9"), "\"\\u2028\\u2029\"");
  EXPECT_EQ(JsonString("\xFF"), "\"\\ufffd\"");
  EXPECT_EQ(JsonString("\xE2\x82\xAC"), "\"\xE2\x82\xAC\"");  // the euro sign stays
}

TEST(HtmlTest, JsonNumbersAndWriter) {
  EXPECT_EQ(JsonNumber(1.5), "1.5");
  EXPECT_EQ(JsonNumber(3.04166666667, 4), "3.042");
  EXPECT_EQ(JsonNumber(std::nan("")), "null");
  EXPECT_EQ(JsonNumber(1.0 / 0.0), "null");
  JsonWriter w;
  w.BeginObject().Key("a").Int(1).Key("b").BeginArray().Number(0.5).String(kAttack).Null();
  w.Bool(true).EndArray().Key("c").Raw("{}").EndObject();
  EXPECT_EQ(w.str(),
            "{\"a\":1,\"b\":[0.5,\"\\u003c/script\\u003e\\u003cimg src=x onerror=alert(1)"
            "\\u003e\",null,true],\"c\":{}}");
}

}  // namespace
}  // namespace mmrl::dashboard
