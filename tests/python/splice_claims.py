"""Replace the claims table of a Markdown file (between <!-- claims:begin --> and
<!-- claims:end -->) with the output of `dhis check-claims`. Used by `just docs-figures`."""

import sys

doc_path, table_path = sys.argv[1], sys.argv[2]
doc = open(doc_path, encoding="utf-8").read()
table = open(table_path, encoding="utf-8").read().strip()
begin, end = "<!-- claims:begin -->\n", "<!-- claims:end -->"
head, rest = doc.split(begin, 1)
_, tail = rest.split(end, 1)
open(doc_path, "w", encoding="utf-8").write(head + begin + table + "\n" + end + tail)
