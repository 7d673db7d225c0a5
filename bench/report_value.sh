# Sourced by the bench scripts.
# value KEY FILE: the first number after "KEY": in a report.json (first match: the
# per_polygon block repeats some keys further down, and memory_bytes.solver comes before
# them).
value() { grep -o "\"$1\": [0-9.e+-]*" "$2" | head -1 | awk '{print $2}'; }
