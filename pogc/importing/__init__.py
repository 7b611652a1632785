"""Importers: circuits users already have (SPICE netlists, POG Modeler's text) written as `.pog` networks.

`circuit` holds what every importer reads into and writes the `.pog` text from; `spice` and `modeler` read
their formats into it (docs/importing.md)."""
