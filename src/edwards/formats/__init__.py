"""The files between two stages: each format's writer, checked reader and version (the theory's
files are the transport stage's own, :mod:`edwards.transport.io`). Its modules are listed in
:mod:`edwards`."""
