# Helpers of the cko workflow: the catalog, loaded and validated before any job runs.
import re

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from cko.pipeline.catalog import load_catalogs
from cko.errors import SpecError


validate(config, "../schemas/config.schema.yaml")


def catalog_paths():
    c = config["catalog"]
    return c if isinstance(c, list) else [c]


def load_entries():
    """Every catalog entry, name -> spec: cko.pipeline.catalog.load_catalogs, the loader `cko` itself uses.

    One implementation: the files are read within bounds, the entries merged
    over the catalog's and the config's fabrication defaults and checked with
    the design schema of `cko design`, names unique and not reserved, relative
    profile paths resolved against the catalog's folder.  A refusal is the
    library's one-line message.
    """
    try:
        return load_catalogs(catalog_paths(), defaults={"fabrication": config.get("fabrication", {})})
    except SpecError as exc:
        raise WorkflowError(str(exc)) from None


ENTRIES = load_entries()
UNITS = [k for k, v in ENTRIES.items() if v["kind"] == "unit"]        # catalog order
DESIGNS = [k for k, v in ENTRIES.items() if v["kind"] != "unit"]


def _alternatives(names):
    return "|".join(re.escape(n) for n in names) or "(?!x)x"


wildcard_constraints:
    design=_alternatives(DESIGNS),
    unit=_alternatives(UNITS),
