//! Leaf-by-leaf comparison of logged and recomputed outputs of one topic:
//! the first difference, and the largest deviation and the number of
//! differing cycles of every field.

use serde::Serialize;

use capstep_logger::leaves::{leaves, names, Leaf};

/// The first difference of an output topic.
#[derive(Debug, Clone)]
pub struct First {
    pub k: u64,
    pub field: usize,
    pub logged: Leaf,
    pub recomputed: Leaf,
    /// Fields that differ in that cycle.
    pub fields_differing: usize,
}

/// Comparison of one output topic over the run.
#[derive(Debug, Clone)]
pub struct Compare {
    pub topic: &'static str,
    /// Field paths, filled when the first difference is found.
    pub fields: Vec<String>,
    /// Largest |logged − recomputed| of each field.
    pub max_dev: Vec<f64>,
    /// Cycles in which each field differed.
    pub differ: Vec<u64>,
    pub first: Option<First>,
    pub compared: u64,
    pub differing_cycles: u64,
    a: Vec<Leaf>,
    b: Vec<Leaf>,
}

impl Compare {
    pub fn new(topic: &'static str) -> Self {
        Self {
            topic,
            fields: Vec::new(),
            max_dev: Vec::new(),
            differ: Vec::new(),
            first: None,
            compared: 0,
            differing_cycles: 0,
            a: Vec::with_capacity(64),
            b: Vec::with_capacity(64),
        }
    }

    /// True when the outputs are identical, bit for bit; records nothing.
    pub fn same<T: Serialize>(&mut self, logged: &T, recomputed: &T) -> anyhow::Result<bool> {
        leaves(logged, &mut self.a)?;
        leaves(recomputed, &mut self.b)?;
        Ok(self.a == self.b)
    }

    /// Compares cycle `k`'s logged and recomputed outputs.
    pub fn check<T: Serialize>(
        &mut self,
        k: u64,
        logged: &T,
        recomputed: &T,
    ) -> anyhow::Result<()> {
        self.compared += 1;
        leaves(logged, &mut self.a)?;
        leaves(recomputed, &mut self.b)?;
        if self.a == self.b {
            return Ok(());
        }
        if self.fields.is_empty() {
            self.fields = names(logged)?;
            self.max_dev = vec![0.0; self.fields.len()];
            self.differ = vec![0; self.fields.len()];
        }
        self.differing_cycles += 1;
        let mut n = 0;
        for (i, (x, y)) in self.a.iter().zip(&self.b).enumerate() {
            if x != y {
                n += 1;
                self.differ[i] += 1;
                self.max_dev[i] = self.max_dev[i].max(x.deviation(*y));
                if self.first.is_none() {
                    self.first = Some(First {
                        k,
                        field: i,
                        logged: *x,
                        recomputed: *y,
                        fields_differing: 0,
                    });
                }
            }
        }
        if let Some(f) = self.first.as_mut().filter(|f| f.k == k) {
            f.fields_differing = n;
        }
        Ok(())
    }

    /// Human-readable lines about the differences (empty when identical).
    pub fn report(&self) -> Vec<String> {
        let Some(f) = &self.first else {
            return Vec::new();
        };
        let mut out = vec![
            format!(
                "{}: {} of {} cycles differ; first at cycle k = {}, field {} ({} field(s) differ in that cycle)",
                self.topic, self.differing_cycles, self.compared, f.k, self.fields[f.field], f.fields_differing
            ),
            format!("  logged:     {}", f.logged),
            format!("  recomputed: {}", f.recomputed),
            "  max |logged - recomputed| per differing field (cycles differing):".to_owned(),
        ];
        for (i, name) in self.fields.iter().enumerate() {
            if self.differ[i] > 0 {
                out.push(format!(
                    "    {name:<24} {:<12.6e} ({})",
                    self.max_dev[i], self.differ[i]
                ));
            }
        }
        out
    }
}
