"""KBTNH tables shipped with wheelrail-jax, as the package data `wheelrail_jax._tables`.

`setup.py` maps that package to this folder so that wheels and editable installs carry the
`.npz` files; `wheelrail_jax.tables_location.find_kbtnh_table` finds them.
"""
