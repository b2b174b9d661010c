# The grasping task of Zanchettin & Rocco (2017), Section 6.3, verbatim.
# scenario: scenarios/paper_push.toml
MoveTo object with
  \compliant-behaviour
  \visibility
  \y-wall>=-0.4;
