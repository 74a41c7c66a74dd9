//! Tests of the arm controllers.
