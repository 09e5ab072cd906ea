#!/usr/bin/python3
"""Parses a Prometheus text-format page (stdin) with the prometheus_client library's own
parser, the one Prometheus' Python ecosystem uses, and prints it as JSON:
{"family": {"type": ..., "samples": [{"name", "labels", "value"}, ...]}, ...}.
Exits 1 with the parser's error when the page does not parse."""
import json
import math
import sys

from prometheus_client.parser import text_string_to_metric_families

try:
    families = {}
    for f in text_string_to_metric_families(sys.stdin.read()):
        families[f.name] = {
            "type": f.type,
            "samples": [{"name": s.name, "labels": s.labels,
                         "value": None if math.isnan(s.value) else s.value}
                        for s in f.samples],
        }
except Exception as e:  # the parser raises ValueError and others on malformed input
    print(f"not a valid Prometheus text page: {e}", file=sys.stderr)
    sys.exit(1)
json.dump(families, sys.stdout)
