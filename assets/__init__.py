"""Vessel meshes of the workbench (glTF binaries and meshes.json), installed as package data.

This folder is the package ``workbench.assets`` in an installed workbench;
``make_meshes.py`` rebuilds its files. Read them with
:func:`workbench.app.views.scene.load_meshes`.
"""
