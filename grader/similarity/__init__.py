"""Who wrote alike: a similarity report per graded function, aware of the template
and of the reference.

The steps, in order (``python -m grader similarity OUT``, :mod:`.compare`):

1. :mod:`.corpus`: every student's kept code per graded function (saved by the
   grader while grading, :mod:`grader.engine.kept`), the hidden reference's, and the
   released notebook's, which counts for nobody;
2. :mod:`.normalise`: each into tokens that renaming, comments, layout, reordering
   independent statements, helpers and dead code do not change;
3. :mod:`.fingerprint`: k-grams of those tokens, hashed and winnowed;
4. :mod:`.score`: every pair of students, per function, by their shared fingerprints;
5. :mod:`.flag`: thresholds from each function's own spread, clusters of three or
   more, and whose code matches the reference;
6. :mod:`.report`: ``OUT/similarity.html`` and ``OUT/similarity.csv``.

A similarity is a reason to look, not a verdict: nothing here changes a grade.
"""
