"""`olistvrp fetch`: download the Kaggle Olist tables into the cache (or --dest)."""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import zipfile
from pathlib import Path

from olistvrp.cli import CommandError
from olistvrp.core.io import atomic_path
from olistvrp.core.paths import cache_dir

KAGGLE_HANDLE = "olistbr/brazilian-ecommerce"
KAGGLE_URL = "https://www.kaggle.com/api/v1/datasets/download/olistbr/brazilian-ecommerce"
ZIP_NAME = "brazilian-ecommerce.zip"

EXAMPLES = (
    "olistvrp fetch",
    "olistvrp fetch --dest data/olist --url https://example.org/brazilian-ecommerce.zip --sha256 HEX",
)

OFFLINE_HINT = (
    "If this machine is offline, download brazilian-ecommerce.zip from "
    "https://www.kaggle.com/datasets/olistbr/brazilian-ecommerce elsewhere and pass "
    "`--raw-dir DIR` to `olistvrp build` (DIR holding the six CSVs, .csv.gz files or the zip), "
    "or set OLISTVRP_DATA to a folder whose olist/ holds them."
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fetch", help="download the Kaggle Olist tables (kagglehub or plain HTTP) into the cache")
    p.add_argument(
        "--dest", type=Path, default=None, help="target folder (default: the cache's olist/, see olistvrp.core.paths)"
    )
    p.add_argument(
        "--url",
        default=None,
        help="download this zip over plain HTTP instead of kagglehub "
        f"(default when no Kaggle credentials: {KAGGLE_URL})",
    )
    p.add_argument("--sha256", default=None, help="expected sha256 of the zip (checked before it is unpacked)")
    p.add_argument("--timeout", type=float, default=5.0, help="connect timeout in seconds (default 5)")
    p.add_argument("--force", action="store_true", help="download again even if the tables are there")
    p.set_defaults(func=run)


def kaggle_credentials() -> bool:
    if os.environ.get("KAGGLE_USERNAME") and os.environ.get("KAGGLE_KEY"):
        return True
    if os.environ.get("KAGGLE_API_TOKEN"):
        return True
    config = Path(os.environ.get("KAGGLE_CONFIG_DIR", Path.home() / ".kaggle"))
    return (config / "kaggle.json").is_file()


def unpack(archive: Path, dest: Path) -> list[Path]:
    """Extract the CSV members of `archive` into `dest` (flat, each file atomically)."""
    written = []
    try:
        with zipfile.ZipFile(archive) as zf:
            for info in zf.infolist():
                base = info.filename.rsplit("/", 1)[-1]
                if info.is_dir() or not base.endswith(".csv"):
                    continue
                with atomic_path(dest / base) as tmp, zf.open(info) as src, open(tmp, "wb") as out:
                    shutil.copyfileobj(src, out, 1 << 20)
                written.append(dest / base)
    except zipfile.BadZipFile:
        raise CommandError(f"{archive} is not a zip file: delete it and run `olistvrp fetch` again") from None
    return written


def _copy_tables(source_dir: Path, dest: Path) -> None:
    for path in sorted(source_dir.rglob("*")):
        if path.is_file() and path.name.endswith((".csv", ".csv.gz", ".zip")):
            with atomic_path(dest / path.name) as tmp:
                shutil.copyfile(path, tmp)


def run(args: argparse.Namespace) -> int:
    # Imported here: they pull in requests and pandas, which `olistvrp --help` need not pay for.
    from olistvrp.etl.download import DownloadError, download
    from olistvrp.etl.raw import TABLE_FILES, find_sources

    dest = args.dest if args.dest is not None else cache_dir() / "olist"
    if not args.force:
        try:
            find_sources(dest)
        except (FileNotFoundError, ValueError):
            pass
        else:
            print(f"the Olist tables are already in {dest} (use --force to download again)")
            return 0
    dest.mkdir(parents=True, exist_ok=True)
    use_kaggle = args.url is None and kaggle_credentials()
    if use_kaggle:
        try:
            import kagglehub

            folder = Path(kagglehub.dataset_download(KAGGLE_HANDLE, force_download=args.force))
            _copy_tables(folder, dest)
        except Exception as error:  # kagglehub raises many kinds; fall back visibly
            print(
                f"olistvrp fetch: kagglehub failed ({error.__class__.__name__}: {error}); "
                f"falling back to plain HTTP from {KAGGLE_URL}",
                file=sys.stderr,
            )
            use_kaggle = False
    if not use_kaggle:
        url = args.url or KAGGLE_URL
        print(f"downloading {url} (plain HTTP)", file=sys.stderr)
        try:
            archive = download(
                url, dest / ZIP_NAME, sha256=args.sha256, timeout=(args.timeout, 60.0), overwrite=args.force
            )
        except DownloadError as error:
            raise CommandError(f"{error}\n{OFFLINE_HINT}") from None
        unpack(archive, dest)
    try:
        find_sources(dest)
    except FileNotFoundError as error:
        raise CommandError(
            f"the download did not hold the expected tables ({', '.join(TABLE_FILES.values())}): {error}"
        ) from None
    print(f"the Olist tables are in {dest}")
    print(f"build a city with: olistvrp build --city sao-paulo --raw-dir {dest}")
    return 0
