"""An input of a generated Xcos diagram driven over time, as a user drives it: its source block (a constant
from the context) made an EXPRESSION of the time, which a TIME_f clock feeds.  A referee's edit of the file,
on its XML; pogc's writer is not used, so that the diagram is the one pogc wrote but for that one block."""

from __future__ import annotations

import xml.etree.ElementTree as ET


def drive_input(text: str, name: str, expression: str) -> str:
    """The diagram `text` with the input `name`'s block `u_<name>` replaced: `expression` (Scilab, of `u1`, the
    time) is its value at each instant."""
    root = ET.fromstring(text)
    cells = root.find("mxGraphModel/root")
    assert cells is not None
    (block,) = [c for c in cells if c.tag == "BasicBlock" and c.get("value") == f"u_{name}"]
    assert block.get("interfaceFunctionName") == "CONST_m", block.attrib
    block.attrib.update(interfaceFunctionName="EXPRESSION", blockType="c", dependsOnU="1", dependsOnT="0",
                        simulationFunctionName="evaluate_expr", simulationFunctionType="C_OR_FORTRAN",
                        style="EXPRESSION")
    exprs = block.find("ScilabString")
    assert exprs is not None
    for child in list(exprs):
        exprs.remove(child)
    exprs.set("height", "3")
    for line, value in enumerate(("1", expression, "0")):
        ET.SubElement(exprs, "data", line=str(line), column="0", value=value)
    block_id = block.get("id")
    port_in, clock_id, clock_out, link = (f"{block_id}:drive{k}" for k in range(4))
    place = list(cells).index(block) + 1
    cells.insert(place, ET.Element("ExplicitInputPort", id=port_in, parent=block_id, ordering="1",
                                   dataType="REAL_MATRIX", dataColumns="1", dataLines="-1", style=""))
    clock = ET.Element("BasicBlock", id=clock_id, parent="0:2:0", interfaceFunctionName="TIME_f", blockType="c",
                       dependsOnU="0", dependsOnT="1", simulationFunctionName="timblk",
                       simulationFunctionType="DEFAULT", style="TIME_f", value=f"clock_{name}")
    ET.SubElement(clock, "ScilabDouble", {"as": "exprs", "height": "0", "width": "0"})
    ET.SubElement(clock, "mxGeometry", {"as": "geometry", "x": "10", "y": "60", "width": "30", "height": "30"})
    cells.append(clock)
    cells.append(ET.Element("ExplicitOutputPort", id=clock_out, parent=clock_id, ordering="1",
                            dataType="REAL_MATRIX", dataColumns="1", dataLines="1", style=""))
    wire = ET.Element("ExplicitLink", id=link, parent="0:2:0", source=clock_out, target=port_in)
    ET.SubElement(wire, "mxGeometry", {"as": "geometry"})
    cells.append(wire)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")
