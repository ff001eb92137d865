# Helpers of the cko workflow: the catalog, loaded and validated before any job runs.
import re

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from cko.pipeline.catalog import load_catalogs
from cko.pipeline.jobs import batches, start_progress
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


#: The run's progress file: every batch job appends a line per entry (cko.pipeline.jobs.progress_line).
PROGRESS = "outputs/logs/progress.jsonl"


onstart:
    start_progress(PROGRESS, len(ENTRIES))


#: The catalog in batches of about batch_size entries: one job each (cko.pipeline.jobs.batches).
BATCHES = batches(list(ENTRIES), config["batch_size"], min_batches=config["min_batches"])


def batch_outputs(names):
    """The declared files of a batch's entries: records, and the pictures the report shows.

    update(): Snakemake leaves them in place when the batch reruns; cko.pipeline.jobs decides per
    entry whether to rebuild them."""
    out = {"records": [], "patterns": [], "models": [], "landscapes": []}
    for name in names:
        d = f"outputs/{name}"
        if ENTRIES[name]["kind"] == "unit":
            out["records"].append(update(f"{d}/analysis.json"))
            out["landscapes"].append(report(update(f"{d}/landscape.png"), category="Units", labels={"unit": name}))
        else:
            out["records"] += [update(f"{d}/design.json"), update(f"{d}/fabrication.json")]
            out["patterns"].append(report(update(f"{d}/pattern.svg"), category="Crease patterns", labels={"design": name}))
            out["models"].append(report(update(f"{d}/model.svg"), category="Models", labels={"design": name}))
    return out
