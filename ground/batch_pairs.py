"""The stereo pairs of a downlink folder: every product described by its mission family, then paired.

Each mission family is one entry of `MISSION_FAMILIES`: which read products it claims and how it
describes one for pairing (`PairingFacts`: rover, camera, eye, motion counter, clock). Pairing is then
the same for every family, the checks of `ground.terrain.check_pair`: same rover, same camera, same
motion counter, clocks within `SAME_TIME_TOLERANCE_S` (or the same sol and solar time where a label
gives no clock), a LEFT image with a RIGHT one. What is not paired is listed with its reason.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ground import m2020_products, msl_products
from ground.navcam_product import NavcamProduct
from ground.products import label_clock_s, read_product, sidecar_paths
from ground.terrain import SAME_TIME_TOLERANCE_S, output_stem, rover_motion_counter
from tracker.errors import VttError
from tracker.mars import rover

EYES = ("LEFT", "RIGHT")


@dataclass(frozen=True)
class PairingFacts:
    """What pairing needs of one product, as its mission family reads it.

    file : the product's path relative to the batch folder (posix); stem : its output stem (PRODUCT_ID)
    family : the MISSION_FAMILIES entry that claimed it; rover : INSTRUMENT_HOST_ID (MER1, MER2, MSL) or M2020
    camera : the instrument without its eye (NAVCAM, FRONT_HAZCAM_A); eye : LEFT, RIGHT or another FRAME_ID
    motion_counter : MER's ROVER_MOTION_COUNTER, M2020's (site, drive); () when the product gives none
    clock_s : spacecraft clock at the shutter, s (None when the label gives none: then sol and
        local_true_solar_time must agree, as `check_pair` asks)
    """

    file: str
    stem: str
    family: str
    rover: str
    camera: str
    eye: str
    motion_counter: tuple[int, ...]
    clock_s: float | None
    sol: int | None
    local_true_solar_time: str | None

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> PairingFacts:
        return PairingFacts(**{**data, "motion_counter": tuple(data["motion_counter"])})

    def observation(self) -> tuple[str, str, str, tuple[int, ...]]:
        """What both eyes of one observation share exactly."""
        return (self.family, self.rover, self.camera, self.motion_counter)

    def same_time(self, other: PairingFacts) -> bool:
        if self.clock_s is not None and other.clock_s is not None:
            return abs(self.clock_s - other.clock_s) <= SAME_TIME_TOLERANCE_S
        return (self.sol, self.local_true_solar_time) == (other.sol, other.local_true_solar_time)


@dataclass(frozen=True)
class MissionFamily:
    """One mission's products: `claims(product)` says whether a read product is one of them, `describe`
    gives its PairingFacts (`family` is then set to this entry's name)."""

    name: str
    claims: Callable[[NavcamProduct], bool]
    describe: Callable[[NavcamProduct, str], PairingFacts]


@dataclass(frozen=True)
class StereoPair:
    """A left and a right product of one observation; `stem` (the left's) keys its journal row."""

    stem: str
    left: str
    right: str


@dataclass(frozen=True)
class Unpaired:
    """A file of the folder that is in no pair, and why."""

    file: str
    reason: str


def camera_of(instrument_id: str) -> str:
    """The instrument's name without its eye: NAVCAM_LEFT -> NAVCAM, FRONT_HAZCAM_RIGHT_A -> FRONT_HAZCAM_A."""
    return "_".join(t for t in instrument_id.strip().upper().split("_") if t not in EYES) or "(no INSTRUMENT_ID)"


def _is_mer(product: NavcamProduct) -> bool:
    return product.source_format == "PDS3" and rover(product.label.get("INSTRUMENT_HOST_ID")) is not None


def _describe_pds3(product: NavcamProduct, file: str) -> PairingFacts:
    """A PDS3 label's facts: INSTRUMENT_HOST_ID, INSTRUMENT_ID, FRAME_ID, ROVER_MOTION_COUNTER (MER's 5
    counters, MSL's 10) and SPACECRAFT_CLOCK_START_COUNT, each checked by the reader."""
    return PairingFacts(file=file, stem=output_stem(product), family="PDS3",
                        rover=str(product.label.get("INSTRUMENT_HOST_ID")).strip().upper(),
                        camera=camera_of(product.instrument_id), eye=product.frame_id.strip().upper(),
                        motion_counter=rover_motion_counter(product),
                        clock_s=label_clock_s(product.label, "SPACECRAFT_CLOCK_START_COUNT", product.path),
                        sol=product.sol, local_true_solar_time=product.local_true_solar_time)


def _is_msl(product: NavcamProduct) -> bool:
    return product.source_format == "PDS3" and msl_products.is_msl_label(product.label)


def _is_m2020(product: NavcamProduct) -> bool:
    return product.source_format == m2020_products.SOURCE_FORMAT


def _describe_m2020(product: NavcamProduct, file: str) -> PairingFacts:
    # the record's site and drive are the counters a move changes (MER's ROVER_MOTION_COUNTER's first two);
    # the reader has checked that both, and sclk, are numbers where given
    counter = tuple(int(product.label[k]) for k in ("site", "drive") if product.label.get(k) is not None)
    clock = product.label.get("sclk")
    return PairingFacts(file=file, stem=output_stem(product), family="M2020", rover="M2020",
                        camera=camera_of(product.instrument_id), eye=product.frame_id.strip().upper(),
                        motion_counter=counter, clock_s=None if clock is None else float(clock),
                        sol=product.sol, local_true_solar_time=product.local_true_solar_time)


#: every mission family a batch pairs, tried in order; a new rover's products are one more entry
MISSION_FAMILIES: tuple[MissionFamily, ...] = (
    MissionFamily("MER", _is_mer, _describe_pds3),
    MissionFamily("MSL", _is_msl, _describe_pds3),
    MissionFamily("M2020", _is_m2020, _describe_m2020),
)


def describe_file(folder: Path, file: str) -> PairingFacts:
    """Read one file of the folder and describe it by the first family that claims it; VttError naming
    the file when it is no product, or one no family pairs."""
    product = read_product(folder / file)
    family = next((f for f in MISSION_FAMILIES if f.claims(product)), None)
    if family is None:
        names = ", ".join(f.name for f in MISSION_FAMILIES)
        host = product.label.get("INSTRUMENT_HOST_ID") if hasattr(product.label, "get") else None
        raise VttError(f"{file}: a {product.source_format} product (INSTRUMENT_HOST_ID {host or '(none)'}) of no "
                       f"mission family that pairs; allowed: {names}")
    return replace(family.describe(product, file), family=family.name)


def describe_files(folder: Path, files: Iterable[str]) -> tuple[list[PairingFacts], list[Unpaired]]:
    """Each file described, or listed with the reason it is not a product to pair."""
    facts: list[PairingFacts] = []
    refused: list[Unpaired] = []
    for file in files:
        try:
            facts.append(describe_file(folder, file))
        except VttError as err:
            refused.append(Unpaired(file, str(err).replace(str(folder / file), file, 1)))
    return facts, refused


def labelled_images(path: Path) -> tuple[Path, ...]:
    """The image files a detached PDS3 label `path` (`.LBL`, any case) may describe by its own name."""
    if path.suffix.lower() != ".lbl":
        return ()
    return tuple(path.with_suffix(s) for s in (".IMG", ".img"))


def candidate_files(folder: Path, *, exclude: Path | None = None) -> tuple[list[str], int]:
    """The files under `folder` (recursively, sorted, relative posix paths) that may be products, and how
    many companions were left out: an M2020 `-metadata.json` or a sidecar YAML beside its image, and the
    `.IMG` beside a detached `.LBL` of the same name (MSL's archive layout: the label is the product's
    description, the image its data). Hidden files and anything under `exclude` (the batch's own output
    folder) are skipped."""
    skip = exclude.resolve() if exclude is not None else None
    paths = [p for p in sorted(folder.rglob("*"))
             if not any(part.startswith(".") for part in p.relative_to(folder).parts)
             and (skip is None or not p.resolve().is_relative_to(skip)) and (p.is_file() or p.is_symlink())]
    present = set(paths)
    companions: set[Path] = set()
    for p in paths:
        for c in (p.with_name(p.stem + m2020_products.METADATA_SUFFIX), *sidecar_paths(p), *labelled_images(p)):
            if c != p and c in present:
                companions.add(c)
    kept = [p.relative_to(folder).as_posix() for p in paths if p not in companions]
    return kept, len(paths) - len(kept)


def pair_products(facts: Sequence[PairingFacts]) -> tuple[list[StereoPair], list[Unpaired]]:
    """Pairs of the described products, and the products left over with their reasons."""
    unpaired: list[Unpaired] = []
    by_stem: dict[str, PairingFacts] = {}
    for f in facts:  # one product in two files (MSL's .IMG and its .LBL) or two copies: pair the first
        first = by_stem.setdefault(f.stem, f)
        if first is not f:
            unpaired.append(Unpaired(f.file, f"the same PRODUCT_ID ({f.stem.upper()}) as {first.file}"))
    groups: dict[tuple[Any, ...], list[PairingFacts]] = defaultdict(list)
    for f in by_stem.values():
        if f.eye not in EYES:
            unpaired.append(Unpaired(f.file, f"FRAME_ID {f.eye or '(missing)'}; allowed: LEFT, RIGHT"))
        else:
            groups[f.observation()].append(f)
    pairs: list[StereoPair] = []
    for members in groups.values():
        lefts = [f for f in members if f.eye == "LEFT"]
        rights = [f for f in members if f.eye == "RIGHT"]
        for left in lefts:
            right = _nearest_in_time(left, rights)
            if right is not None:
                rights.remove(right)
                pairs.append(StereoPair(left.stem, left.file, right.file))
            else:
                unpaired.append(Unpaired(left.file, _why_alone(left, by_stem.values())))
        unpaired.extend(Unpaired(r.file, _why_alone(r, by_stem.values())) for r in rights)
    return sorted(pairs, key=lambda p: p.stem), sorted(unpaired, key=lambda u: u.file)


def _nearest_in_time(f: PairingFacts, others: Sequence[PairingFacts]) -> PairingFacts | None:
    at_time = [o for o in others if f.same_time(o)]
    if not at_time:
        return None
    return min(at_time, key=lambda o: abs((o.clock_s or 0.0) - (f.clock_s or 0.0)))


def _why_alone(f: PairingFacts, everyone: Iterable[PairingFacts]) -> str:
    """Why a product found no other eye: the first check a near candidate fails, as `check_pair` orders them."""
    other = "RIGHT" if f.eye == "LEFT" else "LEFT"
    when = f"clock {f.clock_s:.3f} s" if f.clock_s is not None else f"sol {f.sol} {f.local_true_solar_time}"
    base = f"a {f.eye} {f.camera} of {f.rover} ({when}, motion counter {f.motion_counter}) with no {other} image"
    eyes = [o for o in everyone if o.eye == other and o.family == f.family]
    same_time = [o for o in eyes if f.same_time(o)]
    for o in same_time:
        if o.rover != f.rover:
            return f"{base}: {o.file} is of another rover ({o.rover})"
        if o.camera != f.camera:
            return f"{base}: {o.file} is of another camera ({o.camera})"
        if o.motion_counter != f.motion_counter:
            return f"{base}: {o.file} has motion counter {o.motion_counter} (the rover or its mast moved)"
    return f"{base} within {SAME_TIME_TOLERANCE_S:g} s" if f.clock_s is not None else f"{base} at that time"
