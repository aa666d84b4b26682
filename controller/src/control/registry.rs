//! The control laws by name: what a scenario's `modes` may list. The
//! built-in laws are one line each; a law of one's own is added with
//! [`Registry::register`] (a test adds one from the test crate alone).

use super::law::LawSpec;

/// Registered laws, in registration order.
#[derive(Clone, Debug)]
pub struct Registry {
    laws: Vec<LawSpec>,
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

impl Registry {
    /// The laws this crate provides.
    pub fn builtin() -> Registry {
        Registry {
            laws: vec![super::off::spec(), super::rns::spec(), super::rns_feedback::spec(), super::rns_return::spec()],
        }
    }

    /// Add a law; a name that is already registered is an error.
    pub fn register(&mut self, law: LawSpec) -> Result<(), String> {
        if self.get(&law.name).is_some() {
            return Err(format!("a control law named `{}` is already registered", law.name));
        }
        self.laws.push(law);
        Ok(())
    }

    pub fn get(&self, name: &str) -> Option<&LawSpec> {
        self.laws.iter().find(|l| l.name == name)
    }

    pub fn laws(&self) -> impl Iterator<Item = &LawSpec> {
        self.laws.iter()
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.laws.iter().map(|l| l.name.as_str())
    }
}
