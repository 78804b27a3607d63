"""Knowledge from text: entities and relations extracted from design text, into the graph.

A corpus of end-effector design text, entities (BERT + CRF) and relations (BiLSTM with relation
attention and gating), evaluated, and triples into the graph. ``python -m kgad.extract --help``
lists the commands.
"""
