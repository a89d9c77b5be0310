"""Stage `pools` of `olistvrp build`: raw Kaggle tables -> located, dated order pools and depots."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from olistvrp.cli._lists import comma_list
from olistvrp.manifest import format_funnel
from olistvrp.paths import default_raw_dir
from olistvrp.splits import DEFAULT_DAYS, DEFAULT_START, WITHOUT_ITEMS_POLICIES

_floats = comma_list(float, "numbers")


def _dates(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(","))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("stage pools")
    g.add_argument("--raw-dir", type=Path, default=None,
                   help="folder with the Kaggle Olist tables (.csv, .csv.gz or the zip); "
                   "default $OLISTVRP_DATA/olist, else the cache filled by `olistvrp fetch`")
    g.add_argument("--start", default=DEFAULT_START, help=f"first estimated delivery date kept (default {DEFAULT_START})")
    g.add_argument("--days", type=int, default=DEFAULT_DAYS, help=f"length of the date window in days (default {DEFAULT_DAYS})")
    g.add_argument("--split-fractions", type=_floats, default=(0.6, 0.2, 0.2), metavar="TRAIN,VAL,TEST",
                   help="shares of the orders per split, cut at whole dates (default 0.6,0.2,0.2)")
    g.add_argument("--split-dates", type=_dates, default=None, metavar="D1,D2",
                   help="explicit cuts instead: val starts at D1, test at D2")
    g.add_argument("--orders-without-items", choices=WITHOUT_ITEMS_POLICIES, default="median",
                   help="give orders without items the median demand (reference) or drop them (default median)")


def run(args: argparse.Namespace) -> int:
    raw_dir = args.raw_dir if args.raw_dir is not None else default_raw_dir()
    from olistvrp.pools import build_pools, plot_pools

    result = build_pools(
        raw_dir,
        args.out,
        args.city_area,
        args.seed,
        start=args.start,
        days=args.days,
        split_fractions=args.split_fractions,
        split_dates=args.split_dates,
        without_items=args.orders_without_items,
    )
    print(format_funnel(list(result.funnel), title=f"orders ({args.city_area.name})"))
    print()
    print(format_funnel(list(result.depot_funnel), title="depots"))
    d = result.demand
    print(
        f"\nsplits cut at {result.cuts[0]} (val) and {result.cuts[1]} (test); "
        f"{d.orders_without_items:,} orders without items "
        + (f"got the median demand {d.order_median_ml:,.0f} mL" if args.orders_without_items == "median" else "were dropped")
        + f"; {d.items_without_dimensions:,} items without dimensions got the median item volume "
        f"{d.item_median_ml:,.0f} mL; {d.clipped_high:,} orders clipped to 100 L"
    )
    figure = plot_pools(result.out_dir)
    print(f"wrote {result.out_dir}/pool-{{train,val,test}}.parquet, depots.parquet, manifest.json, {figure.name}",
          file=sys.stderr)
    return 0
