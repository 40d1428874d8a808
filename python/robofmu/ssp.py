"""Reading an SSP 1.0 package (``.ssp``) for the study runner: its system (components,
their FMU sources, connections) and a parameter set's values, checked against the FMUs'
modelDescriptions. ``robofmu build`` writes such packages to ``fmus/ssp/``
(docs/ssp.md); other people's packages work when their system couples by name.

A parameter set is chosen by name: ``<set>.ssd`` in the package (a variant of the system
with that set bound) if there is one, else the whole-system ``resources/<set>.ssv``
(names ``component.variable``) applied over ``SystemStructure.ssd``'s own bindings. With
no name, ``SystemStructure.ssd`` and its bindings (robofmu's packages bind ``nominal``).

Every problem is an ``SspError`` naming the package and the element.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from .master import connections_by_name, extract_root

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
}
DEFAULT_SSD = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"


class SspError(ValueError):
    """A package the study runner cannot run; the message names the element."""


@dataclass
class Component:
    name: str
    source: str  # path inside the package
    digest: str  # sha256 of the FMU's bytes
    md: ModelDescription
    start: dict = field(default_factory=dict)  # parameter set values, by variable name

    @property
    def model(self) -> str:
        return self.md.coSimulation.modelIdentifier


@dataclass
class SspSystem:
    path: Path
    ssd: str  # the SSD the system was read from
    parameter_set: str | None
    components: dict[str, Component]  # in SSD order
    connections: set[tuple[str, str, str, str]]
    digest: str  # sha256 of the .ssp

    def fmu_file(self, component: str) -> Path:
        """The component's FMU, written once per process (content-addressed)."""
        c = self.components[component]
        with zipfile.ZipFile(self.path) as archive:
            return _extracted(c, lambda: archive.read(c.source))


def _parse(archive: zipfile.ZipFile, name: str, where: str):
    try:
        return ET.fromstring(archive.read(name))
    except KeyError:
        raise SspError(f"{where}: the package has no {name}") from None
    except ET.ParseError as e:
        raise SspError(f"{where}/{name}: not well-formed XML: {e}") from None


def _value(element, where: str):
    """(SSP type name, Python value) of an ssv:Real / Integer / Boolean / String / Enumeration."""
    kind = element.tag.rsplit("}", 1)[-1]
    text = element.get("value")
    if text is None:
        raise SspError(f"{where}: ssv:{kind} without a value")
    try:
        if kind == "Real":
            return kind, float(text)
        if kind in ("Integer", "Enumeration"):
            return kind, int(text)
        if kind == "Boolean":
            if text not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return kind, text in ("true", "1")
        if kind == "String":
            return kind, text
    except ValueError:
        raise SspError(f"{where}: {text!r} is not an ssv:{kind} value") from None
    raise SspError(f"{where}: unsupported parameter type ssv:{kind}")


def _parameter_values(root, where: str) -> dict[str, tuple[str, object]]:
    values = {}
    parameters = root if root.tag == f"{{{NS['ssv']}}}ParameterSet" else root.find("ssv:ParameterSet", NS)
    if parameters is None:
        raise SspError(f"{where}: no ssv:ParameterSet")
    for p in parameters.findall("ssv:Parameters/ssv:Parameter", NS):
        name = p.get("name")
        children = list(p)
        if not name or len(children) != 1:
            raise SspError(f"{where}: a parameter needs a name and one value, got {ET.tostring(p, 'unicode')[:120]}")
        values[name] = _value(children[0], f"{where}, parameter {name}")
    return values


def _check_value(where: str, md_name: str, variable, kind: str, value):
    """The value as the FMU variable's type; the SSP type must be the declared one."""
    if variable.type != kind:
        raise SspError(f"{where}: given as {kind}, but {md_name} declares {variable.name} {variable.type}")
    return value


def settable(md) -> dict:
    return {v.name: v for v in md.modelVariables if v.causality == "parameter" and v.variability in ("fixed", "tunable")}


def read_ssp(path: Path | str, parameter_set: str | None = None) -> SspSystem:
    """The system of ``path`` with ``parameter_set``'s values, every element checked."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise SspError(f"{where}: no such SSP package")
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise SspError(f"{where}: not a zip archive (an .ssp is one)") from None
    with archive:
        names = set(archive.namelist())
        overlay: dict[str, tuple[str, object]] = {}
        ssd = DEFAULT_SSD
        if parameter_set is not None:
            if f"{parameter_set}.ssd" in names:
                ssd = f"{parameter_set}.ssd"
            elif f"resources/{parameter_set}.ssv" in names:
                overlay_where = f"{where}/resources/{parameter_set}.ssv"
                overlay = _parameter_values(_parse(archive, f"resources/{parameter_set}.ssv", where), overlay_where)
            else:
                known = sorted({n[:-4] for n in names if n.endswith(".ssd") and "/" not in n and n != DEFAULT_SSD} | {n[len("resources/") : -4] for n in names if n.startswith("resources/") and n.endswith(".ssv") and n.count("/") == 1})
                raise SspError(f"{where}: no parameter set {parameter_set!r} (neither {parameter_set}.ssd nor resources/{parameter_set}.ssv; the package has {known})")
        root = _parse(archive, ssd, where)
        here = f"{where}/{ssd}"
        system = root.find("ssd:System", NS)
        if system is None:
            raise SspError(f"{here}: no ssd:System")
        if system.find("ssd:Elements/ssd:System", NS) is not None:
            raise SspError(f"{here}: nested systems are not supported")
        components: dict[str, Component] = {}
        for element in system.findall("ssd:Elements/ssd:Component", NS):
            name = element.get("name")
            source = element.get("source")
            cwhere = f"{here}, component {name}"
            if element.get("type", FMU_TYPE) != FMU_TYPE:
                raise SspError(f"{cwhere}: type {element.get('type')!r} is not an FMU")
            if not name or not source:
                raise SspError(f"{here}: a component needs a name and a source")
            if name in components:
                raise SspError(f"{cwhere}: two components of that name")
            if source not in names:
                raise SspError(f"{cwhere}: its FMU {source} is not in the package")
            data = archive.read(source)
            digest = hashlib.sha256(data).hexdigest()
            component = Component(name, source, digest, None)
            components[name] = component
            try:
                component.md = read_model_description(str(_extracted(component, lambda data=data: data)))
            except Exception as e:  # noqa: BLE001 — fmpy's reasons vary
                raise SspError(f"{cwhere}: {source} is not a readable FMU: {e}") from None
            if component.md.coSimulation is None:
                raise SspError(f"{cwhere}: {source} is not a co-simulation FMU")
            table = settable(component.md)
            for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                if binding.get("prefix") or binding.find("ssd:ParameterMapping", NS) is not None:
                    raise SspError(f"{cwhere}: parameter bindings with a prefix or a mapping are not supported")
                bsource = binding.get("source")
                if bsource is None:
                    inline = binding.find("ssd:ParameterValues", NS)
                    if inline is None:
                        raise SspError(f"{cwhere}: a parameter binding with neither a source nor values")
                    bwhere, values = f"{cwhere}, inline parameter values", _parameter_values(inline, f"{cwhere}, inline parameter values")
                else:
                    bwhere = f"{where}/{bsource}"
                    values = _parameter_values(_parse(archive, bsource, f"{cwhere}, parameter binding"), bwhere)
                for pname, (kind, value) in values.items():
                    component.start[pname] = _checked(f"{bwhere}, parameter {pname}", component, table, pname, kind, value)
        if not components:
            raise SspError(f"{here}: no components")
        for full, (kind, value) in overlay.items():
            cname, dot, pname = full.partition(".")
            owhere = f"{where}/resources/{parameter_set}.ssv, parameter {full}"
            if not dot or cname not in components:
                raise SspError(f"{owhere}: names no component (they are {list(components)})")
            c = components[cname]
            c.start[pname] = _checked(owhere, c, settable(c.md), pname, kind, value)

        connections = set()
        for element in system.findall("ssd:Connections/ssd:Connection", NS):
            start = (element.get("startElement"), element.get("startConnector"))
            end = (element.get("endElement"), element.get("endConnector"))
            cwhere = f"{here}, connection {start[0]}.{start[1]} → {end[0]}.{end[1]}"
            for (element_name, connector), causality in ((start, "output"), (end, "input")):
                if element_name is None:
                    raise SspError(f"{cwhere}: connections to the system's own connectors are not supported")
                if element_name not in components:
                    raise SspError(f"{cwhere}: no component {element_name!r}")
                variables = {v.name: v for v in components[element_name].md.modelVariables}
                v = variables.get(connector)
                source = components[element_name].source
                if v is None:
                    raise SspError(f"{cwhere}: {source} declares no variable {connector}")
                if v.causality != causality:
                    raise SspError(f"{cwhere}: {connector} of {source} is {v.causality}, not {causality}")
            connections.add((start[0], start[1], end[0], end[1]))
        by_name = connections_by_name({n: c.md for n, c in components.items()})
        for link in sorted(connections - by_name):
            raise SspError(
                f"{here}, connection {link[0]}.{link[1]} → {link[2]}.{link[3]}: the study runner's master couples outputs and inputs of the same name"
                " (one producer per name); this connection is not one of those"
            )
        for link in sorted(by_name - connections):
            raise SspError(f"{here}: {link[2]}.{link[3]} is not connected, but the master would connect it to {link[0]}.{link[1]} (same name)")
    return SspSystem(path, ssd, parameter_set, components, connections, hashlib.sha256(path.read_bytes()).hexdigest())


def _checked(where: str, component: Component, table: dict, name: str, kind: str, value):
    if name not in table:
        raise SspError(f"{where}: {component.source} declares no parameter {name}")
    return _check_value(where, component.source, table[name], kind, value)


def _extracted(component: Component, data) -> Path:
    """The FMU in this process' extraction folder, by content hash (``data()``: its bytes)."""
    target = extract_root() / "ssp" / component.digest[:16] / PurePosixPath(component.source).name
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(".tmp")
        tmp.write_bytes(data())
        tmp.replace(target)
    return target
