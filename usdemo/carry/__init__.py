"""Carrying an emotion across actions (docs/carry.md): ``usdemo learn`` and ``--carry``.

library.py    the library file (TOML): labelled clips, checked with file:line
parts.py      the parts of a relation-aware component a layer maps, as vectors
learn.py      measuring a library and fitting the mapping (kernel ridge over its styles)
model.py      what a carry layer holds; layer.py its USD file
recognise.py  which action of the library a clip does, from its motion
transfer.py   applying a component through a layer, or falling back, saying why
validate.py   leave-one-style-out validation on evaluation cases
"""
