"""Knowledge from text: a corpus of end-effector design text, entities (BERT + CRF) and
relations (BiLSTM with relation attention and gating), evaluated, and triples into the graph.
``python -m kgad.extract --help`` lists the commands."""
