// A guard against inputs nested deeply enough to exhaust the stack of a recursive parser
// (or of the recursive destruction of a parsed tree): the nesting of brackets outside
// strings is measured first, and too deep an input is refused with its line and column.
#pragma once

#include <string>

#include "dirclust/error.h"

namespace dirclust::io::detail {

/// Throws dirclust::Error("FILE:LINE:COL: nesting deeper than LIMIT") when ( [ { nest more
/// than `limit` levels outside double-quoted strings (with backslash escapes). `hashComments`
/// skips '#' comments to the end of the line (USDA).
inline void checkNesting(const std::string& text, const std::string& file, int limit, bool hashComments) {
    int depth = 0, line = 1, column = 0;
    bool inString = false, escaped = false, inComment = false;
    for (const char c : text) {
        ++column;
        if (c == '\n') {
            ++line;
            column = 0;
            inComment = false;
            continue;
        }
        if (inComment) continue;
        if (inString) {
            if (escaped) escaped = false;
            else if (c == '\\') escaped = true;
            else if (c == '"') inString = false;
            continue;
        }
        if (c == '"') inString = true;
        else if (hashComments && c == '#') inComment = true;
        else if (c == '(' || c == '[' || c == '{') {
            if (++depth > limit)
                throw Error(file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": nesting deeper than " +
                            std::to_string(limit) + " levels");
        } else if (c == ')' || c == ']' || c == '}') {
            if (depth > 0) --depth;
        }
    }
}

}  // namespace dirclust::io::detail
