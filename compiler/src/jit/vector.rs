//! Emitting the packs of the [`slp`](super::slp) plan as `f64x2` CLIF.
//!
//! A pack becomes one vector load, arithmetic instruction or store; its operands come
//! from another pack as is, from a broadcast scalar, or from two lanes shuffled
//! together. Lane 0 of an `f64x2` is the low half of the register, where a scalar
//! `f64` lives, so extracting lane 0 costs nothing; lane 1 costs one shuffle.
//!
//! A pair of input words is loaded at its first use, like a scalar input word. Vector
//! memory accesses are marked `notrap` but not `aligned`: the buffers are only 8-byte
//! aligned, and the flag would promise 16.

use super::slp::{Lane, Operand, PackId};
use super::translate::{Deferred, Translator};
use crate::ir::{BinaryOp, Buffer, Inst, Program, UnaryOp, Value};
use cranelift_codegen::ir::{types, ConstantData, Endianness, InstBuilder, MemFlagsData};

type ClifValue = cranelift_codegen::ir::Value;

impl Translator<'_, '_> {
    /// Emits pack `id` and records its vector.
    pub(super) fn translate_pack(&mut self, p: &Program, id: PackId) -> Result<(), String> {
        let [a, _] = self
            .plan
            .lanes(id)
            .ok_or_else(|| format!("pack {id} was undone"))?;
        let operand = |t: &Self, k: usize| {
            t.plan
                .operand(p, id, k)
                .ok_or_else(|| format!("pack {id} has no operand {k}"))
        };
        let v = match p.insts[a.0 as usize] {
            Inst::Load { buf, offset } => self.vector_load(buf, offset)?,
            Inst::Binary { op, .. } => {
                let (x, y) = (operand(self, 0)?, operand(self, 1)?);
                // As for scalars: a fresh input pair goes on the right, last, to fold.
                let swap = matches!(op, BinaryOp::Add | BinaryOp::Mul)
                    && self.is_fresh_pair(x)
                    && !self.is_fresh_pair(y);
                let (x, y) = if swap { (y, x) } else { (x, y) };
                let x = self.vector_operand(p, x)?;
                let y = self.vector_operand(p, y)?;
                let ins = self.builder.ins();
                match op {
                    BinaryOp::Add => ins.fadd(x, y),
                    BinaryOp::Sub => ins.fsub(x, y),
                    BinaryOp::Mul => ins.fmul(x, y),
                    BinaryOp::Div => ins.fdiv(x, y),
                    _ => return Err(format!("{op:?} has no two-lane form")),
                }
            }
            Inst::Unary { op, .. } => {
                let x = operand(self, 0)?;
                let x = self.vector_operand(p, x)?;
                let ins = self.builder.ins();
                match op {
                    UnaryOp::Neg => ins.fneg(x),
                    UnaryOp::Abs => ins.fabs(x),
                    UnaryOp::Sqrt => ins.sqrt(x),
                    _ => return Err(format!("{op:?} has no two-lane form")),
                }
            }
            inst => return Err(format!("pack {id} of {inst:?} has no two-lane form")),
        };
        self.set_vector(id, v);
        Ok(())
    }

    fn set_vector(&mut self, id: PackId, v: ClifValue) {
        let i = id as usize;
        if self.vectors.len() <= i {
            self.vectors.resize(i + 1, None);
        }
        self.vectors[i] = Some(v);
    }

    /// The vector of pack `id`; a pair of input words is loaded here on first use.
    fn vector(&mut self, id: PackId) -> Result<ClifValue, String> {
        if let Some(v) = self.vectors.get(id as usize).copied().flatten() {
            return Ok(v);
        }
        let offset = self
            .input_pair(id)
            .ok_or_else(|| format!("pack {id} used before it is emitted"))?;
        let v = self.vector_load(Buffer::Input, offset)?;
        self.set_vector(id, v);
        Ok(v)
    }

    /// The word offset of pack `id` if it is a pair of input words.
    fn input_pair(&self, id: PackId) -> Option<u32> {
        let [a, _] = self.plan.lanes(id)?;
        match self.deferred_of(a)? {
            Deferred::Input(offset) => Some(offset),
            Deferred::Const(_) => None,
        }
    }

    /// Whether operand `o` is an input pair not loaded yet.
    fn is_fresh_pair(&self, o: Operand) -> bool {
        match o {
            Operand::Pack(id) => {
                self.input_pair(id).is_some()
                    && self.vectors.get(id as usize).copied().flatten().is_none()
            }
            _ => false,
        }
    }

    /// Lane `l` of its pack as a scalar.
    pub(super) fn extract(&mut self, l: Lane) -> Result<ClifValue, String> {
        let v = self.vector(l.pack)?;
        Ok(self.builder.ins().extractlane(v, l.lane))
    }

    /// Words `offset` and `offset + 1` of the input or state buffer.
    fn vector_load(&mut self, buf: Buffer, offset: u32) -> Result<ClifValue, String> {
        let off = Self::byte_offset(offset)?;
        let (base, flags) = match buf {
            // As for scalar loads: read-only all call long, so free to move.
            Buffer::Input => (
                self.inputs,
                MemFlagsData::new()
                    .with_notrap()
                    .with_readonly()
                    .with_can_move(),
            ),
            Buffer::State => (self.state, MemFlagsData::new().with_notrap()),
            Buffer::Output => return Err("load from the output buffer".into()),
        };
        Ok(self.builder.ins().load(types::F64X2, flags, base, off))
    }

    /// Stores pack `id` to words `offset`, `offset + 1` of `buf`.
    pub(super) fn translate_vector_store(
        &mut self,
        buf: Buffer,
        offset: u32,
        id: PackId,
    ) -> Result<(), String> {
        let off = Self::byte_offset(offset)?;
        let v = self.vector(id)?;
        let base = self.store_base(buf)?;
        self.builder
            .ins()
            .store(MemFlagsData::new().with_notrap(), v, base, off);
        Ok(())
    }

    /// The `f64x2` a pack reads as one operand.
    fn vector_operand(&mut self, p: &Program, o: Operand) -> Result<ClifValue, String> {
        match o {
            Operand::Pack(id) => self.vector(id),
            Operand::Splat(x) => self.gather(p, x, x),
            Operand::Gather(x, y) => self.gather(p, x, y),
        }
    }

    /// `[x, y]` from two values, each a constant, a lane of a pack or a scalar; built
    /// once per pair of values (at `opt_level=none` Cranelift merges no copies).
    fn gather(&mut self, p: &Program, x: Value, y: Value) -> Result<ClifValue, String> {
        if let Some(v) = self.gathered.get(&(x, y)) {
            return Ok(*v);
        }
        let v = self.build_gather(p, x, y)?;
        self.gathered.insert((x, y), v);
        Ok(v)
    }

    fn build_gather(&mut self, p: &Program, x: Value, y: Value) -> Result<ClifValue, String> {
        if let (Some(cx), Some(cy)) = (constant(p, x), constant(p, y)) {
            let mut bytes = cx.to_le_bytes().to_vec();
            bytes.extend_from_slice(&cy.to_le_bytes());
            let c = self
                .builder
                .func
                .dfg
                .constants
                .insert(ConstantData::from(bytes));
            return Ok(self.builder.ins().vconst(types::F64X2, c));
        }
        if x == y {
            if let Some(Deferred::Input(offset)) = self.deferred_of(x) {
                // A broadcast load (movddup) needs no shuffle, unlike splatting a lane.
                let word = self.translate_load(Buffer::Input, offset)?;
                return Ok(self.builder.ins().splat(types::F64X2, word));
            }
        }
        if let (Some(lx), Some(ly)) = (self.plan.lane(x), self.plan.lane(y)) {
            let (vx, vy) = (self.vector(lx.pack)?, self.vector(ly.pack)?);
            return Ok(self.shuffle(vx, lx.lane, vy, ly.lane));
        }
        let sx = self.arg(x)?;
        let splat = self.builder.ins().splat(types::F64X2, sx);
        if x == y {
            return Ok(splat);
        }
        let sy = self.arg(y)?;
        Ok(self.builder.ins().insertlane(splat, sy, 1))
    }

    /// `[a[la], b[lb]]`, one shuffle instruction on x86.
    fn shuffle(&mut self, a: ClifValue, la: u8, b: ClifValue, lb: u8) -> ClifValue {
        let little = MemFlagsData::new().with_endianness(Endianness::Little);
        let bytes_a = self.builder.ins().bitcast(types::I8X16, little, a);
        let bytes_b = if a == b {
            bytes_a
        } else {
            self.builder.ins().bitcast(types::I8X16, little, b)
        };
        // Shuffle indices 0..16 pick bytes of the first operand, 16..32 of the second.
        let second = if a == b { 0 } else { 16 };
        let mask: Vec<u8> = (0..8)
            .map(|k| 8 * la + k)
            .chain((0..8).map(|k| second + 8 * lb + k))
            .collect();
        let imm = self
            .builder
            .func
            .dfg
            .immediates
            .push(ConstantData::from(mask));
        let shuffled = self.builder.ins().shuffle(bytes_a, bytes_b, imm);
        self.builder.ins().bitcast(types::F64X2, little, shuffled)
    }
}

/// The value of `v` if it is a constant.
fn constant(p: &Program, v: Value) -> Option<f64> {
    match p.insts.get(v.0 as usize)? {
        Inst::Const(c) => Some(*c),
        _ => None,
    }
}
