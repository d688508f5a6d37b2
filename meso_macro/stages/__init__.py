"""Stage drivers: one module per ``mmc`` subcommand.

Contract (the CLI relies on it)::

    run(cfg: dict, out: h5py.File, upstream: dict[str, h5py.File], progress: bool,
        **options) -> dict

``cfg`` is the resolved config (:func:`meso_macro.config.load_config`), ``out`` the open
temporary artifact (root attributes already written; write datasets with
:func:`meso_macro.artifacts.put`), ``upstream`` the open upstream artifacts by stage name
(``"nft"``, ``"fit"``, ``"fem"``), ``progress`` whether to show tqdm bars on stderr.  The
returned dict is a short JSON-able summary the CLI prints.  Bad input raises
:class:`meso_macro.errors.InputError`; numerical failure :class:`~meso_macro.errors.NumericalError`.
``options`` are stage-specific keywords from the CLI (``fem``: ``output``, the final artifact
path, and ``resume``).  An optional ``finalize(out_path, cfg)`` runs after the artifact is published (side files such as
XDMF).

:mod:`.law` is not a subcommand: it builds the FE's contact law from the fit artifact and the
config (the friction package itself takes parameters only).
"""
