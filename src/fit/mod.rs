//! Garment transfer with grade preservation (the paper's fitting pipeline).
