//! PNG figures with an embedded font (DejaVu Sans, see assets/fonts/DejaVu-LICENSE).
