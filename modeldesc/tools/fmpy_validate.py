"""Optional check: validate the sample modelDescription.xml files against the FMI 2.0 XSD.

Not run by `cargo test` (it needs Python and fmpy). Usage, from the workspace root:

    python3 -m venv .venv && .venv/bin/pip install fmpy lxml
    cargo test -p modeldesc --test xml_output   # writes target/tmp/modeldesc-samples/
    .venv/bin/python modeldesc/tools/fmpy_validate.py target/tmp/modeldesc-samples

fmpy's `read_model_description(..., validate=True)` checks the file against the standard's
XSD and runs fmpy's own consistency checks; any failure raises and exits non-zero.
"""

import glob
import sys

from fmpy.model_description import read_model_description

paths = sorted(glob.glob(f"{sys.argv[1]}/*/modelDescription.xml"))
if not paths:
    sys.exit(f"no */modelDescription.xml under {sys.argv[1]}")
for path in paths:
    description = read_model_description(path, validate=True)
    print(f"{path}: valid, guid {description.guid}, {len(description.modelVariables)} variables")
