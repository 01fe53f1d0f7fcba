"""``pslc lsp``: a language server for PSL rule files and their ``*.schema.toml``.

Needs the ``lsp`` extra (``pip install "pslc[lsp]"``: pygls and lsprotocol);
nothing here is imported by ``import pslc`` or by the other commands.

Modules: :mod:`~pslc.lsp.analysis` (the front end on one document),
:mod:`~pslc.lsp.state` (open documents, schemas, files sharing a schema),
:mod:`~pslc.lsp.server` (pygls, the diagnostics worker), :mod:`~pslc.lsp.features`
(the protocol handlers), and one module per feature group: ``navigate``,
``hover``, ``edits``, ``outline``, ``complete``; ``text`` converts positions
and ``schema_text`` reads schema files from editor text.
"""
