"""Stage `pools` of `olistvrp build`: raw Kaggle tables -> located, dated order pools and depots."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from olistvrp.api import LOCATIONS, BuildResult, PoolOptions
from olistvrp.cli import _values
from olistvrp.cli._lists import comma_list
from olistvrp.etl.splits import DEFAULT_DAYS, DEFAULT_START, WITHOUT_ITEMS_POLICIES
from olistvrp.instances.manifest import format_funnel

_floats = comma_list(float, "numbers")


def _dates(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(","))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("stage pools")
    g.add_argument(
        "--raw-dir",
        type=Path,
        default=None,
        help="folder with the Kaggle Olist tables (.csv, .csv.gz or the zip); "
        "default $OLISTVRP_DATA/olist, else the cache filled by `olistvrp fetch`",
    )
    g.add_argument(
        "--start",
        type=_values.date,
        default=DEFAULT_START,
        help=f"first estimated delivery date kept (default {DEFAULT_START})",
    )
    g.add_argument(
        "--days",
        type=_values.DAYS,
        default=DEFAULT_DAYS,
        help=f"length of the date window in days (default {DEFAULT_DAYS})",
    )
    g.add_argument(
        "--split-fractions",
        type=_floats,
        default=(0.6, 0.2, 0.2),
        metavar="TRAIN,VAL,TEST",
        help="shares of the orders per split, cut at whole dates (default 0.6,0.2,0.2)",
    )
    g.add_argument(
        "--split-dates",
        type=_dates,
        default=None,
        metavar="D1,D2",
        help="explicit cuts instead: val starts at D1, test at D2",
    )
    g.add_argument(
        "--orders-without-items",
        choices=WITHOUT_ITEMS_POLICIES,
        default="median",
        help="give orders without items the median demand (reference) or drop them (default median)",
    )
    g.add_argument(
        "--locations",
        choices=LOCATIONS,
        default="orders",
        help="orders: one customer per located Olist order (default); geolocation: every distinct "
        "geolocation point in the area, demands drawn from the city's order volumes, seeded splits",
    )
    g.add_argument(
        "--geolocation",
        action="append",
        type=Path,
        default=[],
        metavar="FILE",
        help="extra geolocation table (.csv/.csv.gz, Kaggle geolocation columns) for "
        "--locations geolocation; repeatable",
    )
    g.add_argument(
        "--orders",
        type=Path,
        default=None,
        metavar="FILE",
        help="your own orders instead of Olist's (.csv or .parquet: order_id, lat, lng, demand in mL, "
        "optional date); needs --depots",
    )
    g.add_argument(
        "--depots",
        type=Path,
        default=None,
        metavar="FILE",
        help="your depots for --orders (.csv or .parquet: depot_id, lat, lng)",
    )


def options(args: argparse.Namespace) -> PoolOptions:
    return PoolOptions(
        raw_dir=args.raw_dir,
        start=args.start,
        days=args.days,
        split_fractions=args.split_fractions,
        split_dates=args.split_dates,
        orders_without_items=args.orders_without_items,
        locations=args.locations,
        geolocation=tuple(args.geolocation),
        orders=args.orders,
        depots=args.depots,
    )


def summary(result: BuildResult, options: PoolOptions) -> None:
    """What the pools stage made: the funnels, and the split and demand rules that applied."""
    made, city = result.pools, result.city
    assert made is not None and city is not None, "summary of a pools stage that ran"
    if made.source == "user":
        assert options.orders is not None and options.depots is not None
        print(format_funnel(list(made.funnel), title=f"orders ({options.orders.name})"))
        print()
        print(format_funnel(list(made.depot_funnel), title=f"depots ({options.depots.name})"))
        print(
            f"\narea {city.name}: centre {city.lat:.5f},{city.lng:.5f}, box {city.box_km:.2f} km; "
            f"splits {made.split_rule}"
        )
    elif made.source == "geolocation":
        from olistvrp.etl.pools.geolocation import LOCATIONS_NOTE

        print(format_funnel(list(made.funnel), title=f"geolocation points ({city.name})"))
        print()
        print(format_funnel(list(made.depot_funnel), title="depots"))
        print(
            f"\n{LOCATIONS_NOTE} ({made.volumes or 0:,} real orders with items in the area); splits: {made.split_rule}"
        )
    else:
        d, cuts = made.demand, made.cuts
        assert d is not None and cuts is not None, "the orders source records its demands and date cuts"
        print(format_funnel(list(made.funnel), title=f"orders ({city.name})"))
        print()
        print(format_funnel(list(made.depot_funnel), title="depots"))
        print(
            f"\nsplits cut at {cuts[0]} (val) and {cuts[1]} (test); "
            f"{d.orders_without_items:,} orders without items "
            + (
                f"got the median demand {d.order_median_ml:,.0f} mL"
                if options.orders_without_items == "median"
                else "were dropped"
            )
            + f"; {d.items_without_dimensions:,} items without dimensions got the median item volume "
            f"{d.item_median_ml:,.0f} mL; {d.clipped_high:,} orders clipped to 100 L"
        )
    figure = result.pools_figure.name if result.pools_figure is not None else "no figure"
    print(
        f"wrote {made.out_dir}/pool-{{train,val,test}}.parquet, depots.parquet, manifest.json, {figure}",
        file=sys.stderr,
    )
