"""From a packing to its grain and contact tables: loads (eq. 1) and crystallisation
diagnostics (the tables' file format is :mod:`edwards.formats.tables`). Its modules are
listed in :mod:`edwards`."""
