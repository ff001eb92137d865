"""Stage 1, the unit (section 2 of the paper): one layer of ``n`` cells as a truss.

A unit is two rigid regular ``n``-gons (edges ``b`` below, ``a`` above) joined
by ``n`` mountain bars ``c`` and ``n`` valley bars ``d``; its state is the
height ``h`` and the relative twist ``phi``.  Modules, in the order they build
on each other:

* :mod:`~cko.model.unit`: the unit's geometry and its parameters (:class:`Units`, (2.1), (2.3), (2.6));
* :mod:`~cko.model.energy`: the bar energy and its derivatives ((2.2)-(2.10));
* :mod:`~cko.model.roots`: bracketed root finding used by every solver;
* :mod:`~cko.model.folded_flat`: the stationary points of a flat-folded unit (``h = 0``);
* :mod:`~cko.model.states`: zero-energy and stable states, saddles ((2.9)-(2.18));
* :mod:`~cko.model.classify`: the case and phase of a unit (figures 3-4);
* :mod:`~cko.model.analysis`: everything about one unit (:func:`analyze_unit`);
* :mod:`~cko.model.continuation`, :mod:`~cko.model.landscape`: energy surfaces and loading paths;
* :mod:`~cko.model.phase`: phase diagrams and barrier maps over ``(beta, c)``.

Nothing here reads or writes files.
"""
