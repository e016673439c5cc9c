//! Function instances kept across checks against one [`crate::Library`].
//!
//! Checking a library function for given argument types gives the same instance in
//! every law that calls it: its body sees only its parameters, builtins and the
//! library's text. A hot swap checks law after law against the same library, and the
//! larger library functions (`manipulability`: 45 `let`s) cost more to check than the
//! law that calls them; so a clean instance is kept here and reused by the next check.
//!
//! Only instances that are the same whatever law calls them are kept: functions of a
//! library file (not the law file, which is parsed afresh every time), checked without
//! any diagnostic, whose bodies call no other function (such a call names an instance
//! by its index in one law's list). Entries are keyed by the definition's address,
//! stable for as long as the library that holds it, and by the parameter types.

use crate::ast;
use crate::checked::FnInstance;
use crate::types::Ty;
use rustc_hash::FxHashMap;
use std::sync::{Arc, Mutex};

/// A definition (by address) and the parameter types it was checked for.
type Key = (usize, Vec<Ty>);

/// The shared instances of one library. Cloning gives an empty cache: a cloned
/// library's definitions live at other addresses.
#[derive(Default)]
pub struct InstanceCache {
    instances: Mutex<FxHashMap<Key, Arc<FnInstance>>>,
}

impl InstanceCache {
    pub(crate) fn key(def: &ast::FnDef, tys: &[Ty]) -> Key {
        (std::ptr::from_ref(def) as usize, tys.to_vec())
    }

    /// The instance kept for `key`, if any. A poisoned lock (a panic elsewhere while
    /// it was held) only makes the cache miss.
    pub(crate) fn get(&self, key: &Key) -> Option<Arc<FnInstance>> {
        self.instances.lock().ok()?.get(key).cloned()
    }

    pub(crate) fn insert(&self, key: Key, inst: Arc<FnInstance>) {
        if let Ok(mut m) = self.instances.lock() {
            m.insert(key, inst);
        }
    }
}

impl Clone for InstanceCache {
    fn clone(&self) -> Self {
        InstanceCache::default()
    }
}

impl std::fmt::Debug for InstanceCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.instances.lock().map_or(0, |m| m.len());
        f.debug_struct("InstanceCache")
            .field("instances", &n)
            .finish()
    }
}
